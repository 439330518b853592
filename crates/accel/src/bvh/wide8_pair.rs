//! The 8-wide walk of a batch of rays, two rays in flight: each step advances one ray by
//! one node or leaf, then the other. A single ray's walk waits on each node's load before
//! it can choose the next; two independent walks keep two loads in flight where the tree
//! does not fit in the caches.
#![allow(
    unsafe_code,
    reason = "SIMD loads and stores on the node and the uninitialised stack; see SAFETY comments"
)]

use super::block::{Block, Leaves};
use super::wide8::{LEAF, Node8, Ray8, STACK};
use super::wide8_x86::{compress_avx2, compress_avx512, prefetch_next};
use crate::counters::Counter;
use crate::primitive::LeafRay;
use std::arch::x86_64::*;
use std::mem::MaybeUninit;
use whitted_geom::{Ray, TriangleTest};

/// One ray's walk but its stack: what a step reads, made when the ray starts (the ray's
/// values broadcast to all lanes, as the one-ray walk holds them in registers).
pub(super) struct Head<L> {
    o: [__m256; 3],
    inv: [__m256; 3],
    inv_far: [__m256; 3],
    t_min: __m256,
    t_max8: __m256,
    t_max: f32,
    near: [usize; 3],
    far: [usize; 3],
    octant: usize,
    q: LeafRay,
    sp: usize,
    current: u32,
    index: usize,
    v: L,
}

/// One step of a walk: advances it by one node or one leaf, and is false once it has
/// ended. A macro, so that both walks' steps are expanded into the batch loop: as a
/// `#[target_feature]` function (which cannot be `#[inline(always)]`) the step was a call
/// with the walk's state in memory, 30 % more instructions than the one-ray walk.
macro_rules! step8 {
    ($h:expr, $refs:expr, $dist:expr, $nodes:expr, $blocks:expr, $c:expr, $ord:ident, $near:ident, $compress:ident) => {
        'step: {
            let (h, refs, dist) = ($h, $refs, $dist);
            let current = h.current;
            if current & LEAF != 0 {
                if h.v.leaf($blocks, (current & !LEAF) as usize, &h.q, $c) {
                    break 'step false;
                }
                if $ord {
                    h.t_max = h.v.t_max();
                    h.t_max8 = _mm256_set1_ps(h.t_max);
                }
            } else {
                $c.node();
                // SAFETY: as in the single walk: the root or a node reference.
                let n = unsafe { $nodes.get_unchecked(current as usize) };
                // SAFETY: as in the single walk: a row of the node's bounds.
                let row = |k: usize| unsafe { _mm256_load_ps(n.bounds.as_ptr().byte_add(k).cast()) };
                let (o, inv, inv_far) = (&h.o, &h.inv, &h.inv_far);
                let slab =
                    |k: usize, a: usize, s: &[__m256; 3]| _mm256_mul_ps(_mm256_sub_ps(row(k), o[a]), s[a]);
                let (near, far) = (&h.near, &h.far);
                let t_near = _mm256_max_ps(
                    slab(near[0], 0, inv),
                    _mm256_max_ps(slab(near[1], 1, inv), _mm256_max_ps(slab(near[2], 2, inv), h.t_min)),
                );
                let t_far = _mm256_min_ps(
                    slab(far[0], 0, inv_far),
                    _mm256_min_ps(
                        slab(far[1], 1, inv_far),
                        _mm256_min_ps(slab(far[2], 2, inv_far), h.t_max8),
                    ),
                );
                let hit = _mm256_cmp_ps::<_CMP_LE_OQ>(t_near, t_far);
                let hits = _mm256_movemask_ps(hit);
                if hits != 0 && hits & (hits - 1) == 0 {
                    h.current = n.child[hits.trailing_zeros() as usize & 7];
                    break 'step true;
                }
                if !$near && hits.count_ones() == 2 {
                    let (lo, hi) =
                        (hits.trailing_zeros() as usize & 7, (31 - hits.leading_zeros()) as usize & 7);
                    let next = n.child[lo];
                    debug_assert!(h.sp < STACK);
                    // SAFETY: sp < STACK, as in the single walk.
                    unsafe { refs.get_unchecked_mut(h.sp).write(next) };
                    h.sp += 1;
                    h.current = n.child[hi];
                    prefetch_next($nodes, $blocks, next);
                    break 'step true;
                }
                if hits != 0 {
                    let shifts = _mm256_setr_epi32(0, 4, 8, 12, 16, 20, 24, 28);
                    let order = if $near { n.order[h.octant] } else { 0x7654_3210 };
                    let perm = _mm256_srlv_epi32(_mm256_set1_epi32(order as i32), shifts);
                    let mask = _mm256_movemask_ps(_mm256_permutevar8x32_ps(hit, perm));
                    let idx = $compress(mask, perm);
                    // SAFETY: `child` is 32 bytes at a 32-byte boundary of the node.
                    let child = unsafe { _mm256_load_si256(n.child.as_ptr().cast()) };
                    let sp = h.sp;
                    debug_assert!(sp + 8 <= STACK);
                    // SAFETY: sp + 8 ≤ STACK, as in the single walk.
                    unsafe {
                        _mm256_storeu_si256(
                            refs.as_mut_ptr().add(sp).cast(),
                            _mm256_permutevar8x32_epi32(child, idx),
                        );
                        if $ord {
                            _mm256_storeu_ps(
                                dist.as_mut_ptr().add(sp).cast(),
                                _mm256_permutevar8x32_ps(t_near, idx),
                            );
                        }
                    }
                    let last = 31 - mask.leading_zeros();
                    h.current = n.child[(if $near { order >> (4 * last) } else { last } & 7) as usize];
                    h.sp = sp + mask.count_ones() as usize - 1;
                    if h.sp > 0 {
                        // SAFETY: 0 < sp ≤ STACK, entry sp - 1 written by this store or earlier.
                        prefetch_next($nodes, $blocks, unsafe { refs.get_unchecked(h.sp - 1).assume_init() });
                    }
                    break 'step true;
                }
            }
            loop {
                if h.sp == 0 {
                    break 'step false;
                }
                h.sp -= 1;
                // SAFETY: as in the single walk: entries below sp were written.
                let (r, t) = unsafe {
                    (
                        refs.get_unchecked(h.sp).assume_init(),
                        if $ord { dist.get_unchecked(h.sp).assume_init() } else { 0.0 },
                    )
                };
                if !$ord || t <= h.t_max {
                    h.current = r;
                    break 'step true;
                }
            }
        }
    };
}

macro_rules! pair8 {
    ($head:ident, $batch:ident, $features:literal, $compress:ident) => {
        /// The walk of a valid ray, at the root.
        #[target_feature(enable = $features)]
        #[inline]
        fn $head<C: Counter, L: Leaves<C>>(r: &Ray, test: TriangleTest, v: L, index: usize) -> Head<L> {
            let ray = Ray8::new(r);
            let t_max = v.t_max();
            let splat = |x: f32| _mm256_set1_ps(x);
            Head {
                o: ray.origin.map(splat),
                inv: ray.inv.map(splat),
                inv_far: ray.inv_far.map(splat),
                t_min: splat(ray.t_min),
                t_max,
                t_max8: splat(t_max),
                near: ray.near.map(|k| k * size_of::<[f32; 8]>()),
                far: ray.far.map(|k| k * size_of::<[f32; 8]>()),
                octant: ray.octant,
                q: LeafRay::new(r, test),
                sp: 0,
                current: 0,
                index,
                v,
            }
        }
        /// Walks every ray of `rays`, two at a time, handing each ray's visitor to `done`
        /// with its index once its walk ends.
        #[target_feature(enable = $features)]
        pub(super) fn $batch<
            C: Counter,
            L: Leaves<C>,
            D: FnMut(usize, &L),
            const ORDERED: bool,
            const NEAR: bool,
        >(
            nodes: &[Node8],
            blocks: &[Block],
            rays: &[Ray],
            test: TriangleTest,
            make: impl Fn(&Ray) -> L,
            mut done: D,
            c: &mut C,
        ) {
            let mut next = 0usize;
            // Starts the walk of the next valid ray in `h`, the invalid ones before it ended
            // at once; false when no ray is left. (In place: a head returned and moved
            // into place was 12 % more instructions on the bunny's incoherent rays.)
            let mut refill = |h: &mut Head<L>, done: &mut D| -> bool {
                while next < rays.len() {
                    let (i, r) = (next, &rays[next]);
                    next += 1;
                    let v = make(r);
                    if nodes.is_empty() || !r.is_valid() {
                        done(i, &v);
                        continue;
                    }
                    *h = $head(r, test, v, i);
                    return true;
                }
                false
            };
            let Some(first) = rays.first() else { return };
            // Placeholders until `refill` starts a ray in each.
            let (mut a, mut b) = ($head(first, test, make(first), 0), $head(first, test, make(first), 0));
            // Each walk's stack, uninitialised and made in place. (Kept in one struct with
            // the head, the walks were moved into place at each call, 3.7 KB each: a
            // quarter of a Cornell box render's instructions at 16 camera rays a call. As
            // arrays of walks stepped in a loop over them, 6 to 12 % more instructions
            // than these two named walks.)
            let (mut refs_a, mut dist_a) =
                ([MaybeUninit::<u32>::uninit(); STACK], [MaybeUninit::<f32>::uninit(); STACK]);
            let (mut refs_b, mut dist_b) =
                ([MaybeUninit::<u32>::uninit(); STACK], [MaybeUninit::<f32>::uninit(); STACK]);
            let mut live_a = refill(&mut a, &mut done);
            let mut live_b = refill(&mut b, &mut done);
            while live_a && live_b {
                if !step8!(&mut a, &mut refs_a, &mut dist_a, nodes, blocks, c, ORDERED, NEAR, $compress) {
                    done(a.index, &a.v);
                    live_a = refill(&mut a, &mut done);
                }
                if !step8!(&mut b, &mut refs_b, &mut dist_b, nodes, blocks, c, ORDERED, NEAR, $compress) {
                    done(b.index, &b.v);
                    live_b = refill(&mut b, &mut done);
                }
            }
            // One walk is left at most: no ray was there to start in the one that ended.
            if live_a {
                while step8!(&mut a, &mut refs_a, &mut dist_a, nodes, blocks, c, ORDERED, NEAR, $compress) {}
                done(a.index, &a.v);
            }
            if live_b {
                while step8!(&mut b, &mut refs_b, &mut dist_b, nodes, blocks, c, ORDERED, NEAR, $compress) {}
                done(b.index, &b.v);
            }
        }
    };
}

pair8!(head_avx2, batch_avx2, "avx2,popcnt,bmi1,bmi2,lzcnt", compress_avx2);
pair8!(head_avx512, batch_avx512, "avx2,popcnt,bmi1,bmi2,lzcnt,avx512f,avx512vl", compress_avx512);
