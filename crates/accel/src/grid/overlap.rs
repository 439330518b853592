//! Which cells a primitive touches: exact triangle–box and sphere–box overlap, made
//! conservative by widening the box.

use whitted_geom::{Aabb, Sphere, Vec3};

/// Whether the triangle overlaps the box, by the separating axis theorem over the 13
/// candidate axes: the box's three face normals, the triangle's normal, and the nine cross
/// products of box and triangle edges (Akenine-Möller 2001, "Fast 3D Triangle-Box Overlap
/// Testing", JGT 6(1), §3).
#[must_use]
pub fn triangle_box(tri: &[Vec3; 3], b: &Aabb) -> bool {
    let c = b.centroid();
    let h = 0.5 * (b.max - b.min);
    let v = [tri[0] - c, tri[1] - c, tri[2] - c];
    // The box's face normals: the triangle's bounds against the box's.
    for axis in 0..3 {
        let lo = v[0][axis].min(v[1][axis]).min(v[2][axis]);
        let hi = v[0][axis].max(v[1][axis]).max(v[2][axis]);
        if lo > h[axis] || hi < -h[axis] {
            return false;
        }
    }
    let e = [v[1] - v[0], v[2] - v[1], v[0] - v[2]];
    // The nine edge × axis directions.
    for edge in e {
        for axis in [Vec3::X, Vec3::Y, Vec3::Z] {
            let a = axis.cross(edge);
            if a == Vec3::ZERO {
                continue;
            }
            let p = [a.dot(v[0]), a.dot(v[1]), a.dot(v[2])];
            let r = h.x * a.x.abs() + h.y * a.y.abs() + h.z * a.z.abs();
            if p[0].min(p[1]).min(p[2]) > r || p[0].max(p[1]).max(p[2]) < -r {
                return false;
            }
        }
    }
    // The triangle's plane against the box.
    let n = e[0].cross(e[1]);
    let r = h.x * n.x.abs() + h.y * n.y.abs() + h.z * n.z.abs();
    n.dot(v[0]).abs() <= r
}

/// Whether the sphere overlaps the box: the squared distance from the centre to the box is
/// at most R² (Arvo 1990, "A Simple Method for Box-Sphere Intersection Testing",
/// *Graphics Gems*).
#[must_use]
pub fn sphere_box(s: &Sphere, b: &Aabb) -> bool {
    let nearest = s.center.clamp(b.min, b.max);
    (nearest - s.center).length_squared() <= s.radius * s.radius
}

#[cfg(test)]
mod tests {
    use super::*;

    fn unit() -> Aabb {
        Aabb::new(Vec3::ZERO, Vec3::ONE)
    }

    #[test]
    fn triangles_inside_crossing_and_outside() {
        let inside = [Vec3::splat(0.2), Vec3::new(0.8, 0.2, 0.3), Vec3::new(0.3, 0.7, 0.6)];
        assert!(triangle_box(&inside, &unit()));
        let crossing = [Vec3::new(-5.0, 0.5, -5.0), Vec3::new(5.0, 0.5, -5.0), Vec3::new(0.0, 0.5, 5.0)];
        assert!(triangle_box(&crossing, &unit()), "a huge triangle through the box");
        let beside = [Vec3::new(2.0, 0.0, 0.0), Vec3::new(3.0, 0.0, 0.0), Vec3::new(2.0, 1.0, 0.0)];
        assert!(!triangle_box(&beside, &unit()));
        // Its bounds overlap the box but an edge axis separates it: cuts the corner nearby.
        let near_corner = [Vec3::new(1.5, 0.6, 0.5), Vec3::new(0.6, 1.5, 0.5), Vec3::new(1.5, 1.5, 0.5)];
        assert!(!triangle_box(&near_corner, &unit()));
        // Its bounds hold the box, but its plane passes by a corner.
        let tilted = [Vec3::new(3.3, 0.0, 0.0), Vec3::new(0.0, 3.3, 0.0), Vec3::new(0.0, 0.0, 3.3)];
        assert!(!triangle_box(&tilted, &unit()));
        let tilted_in = [Vec3::new(2.0, 0.0, 0.0), Vec3::new(0.0, 2.0, 0.0), Vec3::new(0.0, 0.0, 2.0)];
        assert!(triangle_box(&tilted_in, &unit()));
        // Touching the face counts (closed boxes).
        let touching = [Vec3::new(1.0, 0.2, 0.2), Vec3::new(1.0, 0.8, 0.2), Vec3::new(1.0, 0.5, 0.8)];
        assert!(triangle_box(&touching, &unit()));
    }

    #[test]
    fn spheres() {
        assert!(sphere_box(&Sphere::new(Vec3::splat(0.5), 0.1), &unit()));
        assert!(sphere_box(&Sphere::new(Vec3::new(1.5, 0.5, 0.5), 0.6), &unit()));
        assert!(!sphere_box(&Sphere::new(Vec3::new(1.5, 1.5, 1.5), 0.8), &unit()));
        assert!(sphere_box(&Sphere::new(Vec3::new(1.5, 1.5, 1.5), 0.9), &unit()));
    }
}
