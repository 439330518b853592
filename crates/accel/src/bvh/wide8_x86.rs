//! The 8-wide walks in AVX2 and AVX-512, selected once per structure (never per ray) by
//! [`Kernel`], which is made only after the CPU was found to have the instructions.
//!
//! Per node: the eight slab tests in 8-lane registers; the hit lanes permuted into the
//! node's far-to-near order for the ray's octant (`Node8::order`) and compressed to the
//! front (a 256-entry table of positions, or `vpcompressd` on AVX-512); all of them
//! stored to the stack in one unconditional store, with their entry distances; the
//! nearest taken as the next node. No branch depends on which children were hit, only on
//! whether any was (tinybvh's BVH8_CPU walk does the same) and whether exactly one was
//! (that child is the next node at once, without the permutation, compression and store)
//! or, in the unordered walk, exactly two (pushed and taken in scalar code).
#![allow(
    unsafe_code,
    reason = "SIMD loads and stores on the node and the uninitialised stack; see SAFETY comments"
)]

use super::block::{Block, Leaves};
use super::wide8::{Isa, LEAF, Node8, Ray8, STACK};
use crate::counters::Counter;
use crate::primitive::LeafRay;
use std::arch::x86_64::*;
use std::mem::MaybeUninit;
use whitted_geom::{Ray, TriangleTest};

/// For every 8-bit mask, the positions of its set bits in increasing order, as 4-bit
/// fields from the lowest.
static COMPRESS: [u32; 256] = {
    let mut table = [0u32; 256];
    let mut m = 0;
    while m < 256 {
        let (mut bit, mut k, mut fields) = (0, 0, 0u32);
        while bit < 8 {
            if m >> bit & 1 == 1 {
                fields |= (bit as u32) << (4 * k);
                k += 1;
            }
            bit += 1;
        }
        table[m] = fields;
        m += 1;
    }
    table
};

/// The lanes of `idx` selected by `mask`, moved to the front in order (AVX2: by table).
#[target_feature(enable = "avx2")]
#[inline]
pub(super) fn compress_avx2(mask: i32, idx: __m256i) -> __m256i {
    let shifts = _mm256_setr_epi32(0, 4, 8, 12, 16, 20, 24, 28);
    let fields = _mm256_srlv_epi32(_mm256_set1_epi32(COMPRESS[mask as usize & 255] as i32), shifts);
    _mm256_permutevar8x32_epi32(idx, _mm256_and_si256(fields, _mm256_set1_epi32(15)))
}

/// The lanes of `idx` selected by `mask`, moved to the front in order (AVX-512 VL).
#[target_feature(enable = "avx2,avx512f,avx512vl")]
#[inline]
pub(super) fn compress_avx512(mask: i32, idx: __m256i) -> __m256i {
    _mm256_maskz_compress_epi32(mask as u8, idx)
}

/// Fetches the first three lines of what `r` refers to, the next entry the walk will pop,
/// while it walks the nearest child: a node's boxes, or a leaf's first block (192 bytes,
/// three lines too). Chosen without a branch: as a branch on the reference's kind it
/// mispredicted 1.6 times a query on the bunny's incoherent rays (callgrind).
#[target_feature(enable = "sse")]
#[inline]
pub(super) fn prefetch_next(nodes: &[Node8], blocks: &[Block], r: u32) {
    // Prefetching reads nothing: an address past the nodes or the blocks is harmless.
    let node = nodes.as_ptr().wrapping_add(r as usize).cast::<i8>();
    let block = blocks.as_ptr().wrapping_add((r & !LEAF) as usize).cast::<i8>();
    let p = std::hint::select_unpredictable(r & LEAF == 0, node, block);
    _mm_prefetch::<_MM_HINT_T0>(p);
    _mm_prefetch::<_MM_HINT_T0>(p.wrapping_add(64));
    _mm_prefetch::<_MM_HINT_T0>(p.wrapping_add(128));
}

/// Stamps out one walk per instruction set: the same body, compiled with each set's
/// features and its compress step.
macro_rules! walk8 {
    ($(#[$doc:meta])* $name:ident, $features:literal, $compress:ident) => {
        $(#[$doc])*
        #[target_feature(enable = $features)]
        fn $name<C: Counter, L: Leaves<C>, const ORDERED: bool, const NEAR: bool>(
            nodes: &[Node8],
            blocks: &[Block],
            r: &Ray,
            test: TriangleTest,
            v: &mut L,
            c: &mut C,
        ) {
            if nodes.is_empty() || !r.is_valid() {
                return;
            }
            // Prepared here, in this instruction set, rather than by the caller: the
            // caller's preparation was compiled for the baseline set (SSE2).
            let q = &LeafRay::new(r, test);
            let ray = Ray8::new(r);
            let splat = |x: f32| _mm256_set1_ps(x);
            let (o, inv, inv_far) = (ray.origin.map(splat), ray.inv.map(splat), ray.inv_far.map(splat));
            let t_min = _mm256_set1_ps(ray.t_min);
            // The rows' byte offsets in a node, made once: as row indices they were shifted
            // again at every node.
            let (near, far) = (ray.near.map(|k| k * size_of::<[f32; 8]>()), ray.far.map(|k| k * size_of::<[f32; 8]>()));
            let shifts = _mm256_setr_epi32(0, 4, 8, 12, 16, 20, 24, 28);
            let mut refs = [MaybeUninit::<u32>::uninit(); STACK];
            let mut dist = [MaybeUninit::<f32>::uninit(); STACK];
            let mut sp = 0usize;
            let mut current = 0u32;
            // The visitor's t_max, as a scalar and in all lanes, read again only after a
            // leaf of the closest-hit walk (which alone lowers it): read through `v` at
            // every node, it was a load and a broadcast there.
            let mut t_max = v.t_max();
            let mut t_max8 = _mm256_set1_ps(t_max);
            loop {
                if current & LEAF != 0 {
                    if v.leaf(blocks, (current & !LEAF) as usize, q, c) {
                        return;
                    }
                    if ORDERED {
                        t_max = v.t_max();
                        t_max8 = _mm256_set1_ps(t_max);
                    }
                } else {
                    c.node();
                    // SAFETY: `current` is the root (the tree is not empty, checked above) or
                    // a child reference without the leaf flag, which the collapse writes only
                    // as the index of a node it has pushed to `nodes`. (Unchecked: the bounds
                    // check was three instructions of every node visit.)
                    let n = unsafe { nodes.get_unchecked(current as usize) };
                    // SAFETY: k is 32 times one of `ray.near` or `ray.far`, all below 6
                    // (`Ray8::new`), so the row is inside the node; each row is 32 bytes at a
                    // 32-byte boundary of the 64-byte aligned node, as `_mm256_load_ps`
                    // requires. (Unchecked: the six bounds checks were a fifth of the walk's
                    // branches.)
                    let row = |k: usize| unsafe { _mm256_load_ps(n.bounds.as_ptr().byte_add(k).cast()) };
                    let slab = |k: usize, a: usize, s: &[__m256; 3]| _mm256_mul_ps(_mm256_sub_ps(row(k), o[a]), s[a]);
                    // As in the scalar slab test, the accumulated bound is the second
                    // operand of max and min, so a NaN lane (0·∞) leaves it unchanged.
                    let t_near = _mm256_max_ps(
                        slab(near[0], 0, &inv),
                        _mm256_max_ps(slab(near[1], 1, &inv), _mm256_max_ps(slab(near[2], 2, &inv), t_min)),
                    );
                    let t_far = _mm256_min_ps(
                        slab(far[0], 0, &inv_far),
                        _mm256_min_ps(
                            slab(far[1], 1, &inv_far),
                            _mm256_min_ps(slab(far[2], 2, &inv_far), t_max8),
                        ),
                    );
                    let hit = _mm256_cmp_ps::<_CMP_LE_OQ>(t_near, t_far);
                    let hits = _mm256_movemask_ps(hit);
                    if hits != 0 && hits & (hits - 1) == 0 {
                        // One child hit: it is the next node, with no order to apply and
                        // nothing to push. The branch ends the walk's data dependence of the
                        // next node on the permutation and compression below where it is
                        // predicted: in three alternating timed runs each (idle), shadow
                        // closest +19 % on the bunny and +15 % on the dragon, primary +5 to
                        // +10 %, incoherent rays within noise.
                        current = n.child[hits.trailing_zeros() as usize & 7];
                        continue;
                    }
                    if !NEAR && hits.count_ones() == 2 {
                        // Two children hit, in slot order: the higher slot is the next node and the
                        // lower is pushed, as the compression below would order them.
                        let (lo, hi) = (hits.trailing_zeros() as usize & 7, (31 - hits.leading_zeros()) as usize & 7);
                        let next = n.child[lo];
                        debug_assert!(sp < STACK);
                        // SAFETY: sp < STACK, as for the vector store below.
                        unsafe { refs.get_unchecked_mut(sp).write(next) };
                        sp += 1;
                        current = n.child[hi];
                        prefetch_next(nodes, blocks, next);
                        continue;
                    }
                    if hits != 0 {
                        let order = if NEAR { n.order[ray.octant] } else { 0x7654_3210 };
                        // Lane k holds the order shifted right by 4k: slot k's field in its
                        // low bits and the later fields above, which no use reads (every use
                        // is a `vpermd` index, of which only the low three bits count).
                        // Masked, the mask was permuted along with it: three instructions
                        // a push.
                        let perm = _mm256_srlv_epi32(_mm256_set1_epi32(order as i32), shifts);
                        let mask = _mm256_movemask_ps(_mm256_permutevar8x32_ps(hit, perm));
                        let idx = $compress(mask, perm);
                        // SAFETY: `child` is 32 bytes at a 32-byte boundary of the node.
                        let child = unsafe { _mm256_load_si256(n.child.as_ptr().cast()) };
                        debug_assert!(sp + 8 <= STACK);
                        // SAFETY: sp + 8 ≤ STACK: a node adds at most 7 entries, and the stack
                        // holds at most 7 per level of the path from the root, whose length
                        // the builder bounds by MAX_DEPTH (see `STACK`).
                        unsafe {
                            _mm256_storeu_si256(refs.as_mut_ptr().add(sp).cast(), _mm256_permutevar8x32_epi32(child, idx));
                            if ORDERED {
                                _mm256_storeu_ps(dist.as_mut_ptr().add(sp).cast(), _mm256_permutevar8x32_ps(t_near, idx));
                            }
                        }
                        // The nearest hit child is the last in the order: visit it now, leave
                        // the others on the stack.
                        let last = 31 - mask.leading_zeros();
                        // In slot order, the slot itself: the shift of the identity order was
                        // not folded away (six instructions a node).
                        current = n.child[(if NEAR { order >> (4 * last) } else { last } & 7) as usize];
                        sp += mask.count_ones() as usize - 1;
                        // The next to be popped, if it is a node: fetch the lines of its boxes
                        // while the nearest child is walked (+6 % incoherent closest, +10 %
                        // or more incoherent any-hit on the dragon in three alternating
                        // timed runs; neutral on the bunny, which fits in cache).
                        if sp > 0 {
                            // SAFETY: 0 < sp ≤ STACK, and entry sp - 1 was written by this store
                            // or an earlier one.
                            prefetch_next(nodes, blocks, unsafe { refs.get_unchecked(sp - 1).assume_init() });
                        }
                        continue;
                    }
                }
                loop {
                    if sp == 0 {
                        return;
                    }
                    sp -= 1;
                    // SAFETY: sp < STACK, and entries below the old sp were written by the
                    // stores above (sp only grows by the number of lanes just stored, less the
                    // one visited at once).
                    let (r, t) = unsafe {
                        (
                            refs.get_unchecked(sp).assume_init(),
                            if ORDERED { dist.get_unchecked(sp).assume_init() } else { 0.0 },
                        )
                    };
                    if !ORDERED || t <= t_max {
                        current = r;
                        break;
                    }
                }
            }
        }
    };
}

walk8!(
    /// The AVX2 walk.
    walk_avx2,
    "avx2,popcnt,bmi1,bmi2,lzcnt",
    compress_avx2
);
walk8!(
    /// The AVX-512 walk.
    walk_avx512,
    "avx2,popcnt,bmi1,bmi2,lzcnt,avx512f,avx512vl",
    compress_avx512
);

/// The walk an 8-wide tree uses, decided once when it is built. Only [`Kernel::new`]
/// makes one, after checking that the CPU runs it.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(super) struct Kernel(Isa);

impl Kernel {
    /// The kernel for `isa` (resolved: `Auto` picks the best), or the portable one when
    /// this CPU lacks the instructions.
    pub(super) fn new(isa: Isa) -> Self {
        let isa = isa.resolve();
        Self(if isa.available() { isa } else { Isa::Portable })
    }

    /// The instruction set in use.
    pub(super) fn isa(self) -> Isa {
        self.0
    }

    /// Walks the tree (see `wide8::walk` for what `ORDERED` and `NEAR` mean).
    #[inline(always)]
    pub(super) fn walk<C: Counter, L: Leaves<C>, const ORDERED: bool, const NEAR: bool>(
        self,
        nodes: &[Node8],
        blocks: &[Block],
        ray: &Ray,
        test: TriangleTest,
        v: &mut L,
        c: &mut C,
    ) {
        match self.0 {
            // SAFETY: `Kernel::new` chose this set only where the CPU has AVX2, POPCNT, BMI1,
            // BMI2 and LZCNT (`Isa::available`).
            Isa::Avx2 => unsafe { walk_avx2::<C, L, ORDERED, NEAR>(nodes, blocks, ray, test, v, c) },
            // SAFETY: likewise for AVX-512 F and VL and the AVX2 walk's sets.
            Isa::Avx512 => unsafe { walk_avx512::<C, L, ORDERED, NEAR>(nodes, blocks, ray, test, v, c) },
            Isa::Auto | Isa::Portable => {
                super::wide8::walk::<C, L, ORDERED, NEAR>(nodes, blocks, ray, test, v, c)
            }
        }
    }

    /// Walks each ray of `rays` with a visitor made by `make`, handing it to `done` with
    /// the ray's index once the walk ends: two rays at a time where the CPU has AVX2
    /// (`wide8_pair.rs`), one after the other on the portable path. Each ray's answer is
    /// the one [`Kernel::walk`] gives.
    #[inline(always)]
    #[allow(clippy::too_many_arguments, reason = "the batch walk's own arguments and the kernel")]
    pub(super) fn batch<C: Counter, L: Leaves<C>, const ORDERED: bool, const NEAR: bool>(
        self,
        nodes: &[Node8],
        blocks: &[Block],
        rays: &[Ray],
        test: TriangleTest,
        make: impl Fn(&Ray) -> L,
        done: impl FnMut(usize, &L),
        c: &mut C,
    ) {
        match self.0 {
            // SAFETY: as in `walk`: the CPU has the AVX2 walk's sets.
            Isa::Avx2 => unsafe {
                super::wide8_pair::batch_avx2::<C, L, _, ORDERED, NEAR>(
                    nodes, blocks, rays, test, make, done, c,
                );
            },
            // SAFETY: as in `walk`: the CPU has the AVX-512 walk's sets.
            Isa::Avx512 => unsafe {
                super::wide8_pair::batch_avx512::<C, L, _, ORDERED, NEAR>(
                    nodes, blocks, rays, test, make, done, c,
                );
            },
            Isa::Auto | Isa::Portable => {
                super::wide8::batch::<C, L, ORDERED, NEAR>(nodes, blocks, rays, test, make, done, c)
            }
        }
    }
}
