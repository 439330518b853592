//! Cameras: pinhole perspective and orthographic.
//!
//! **Pixel convention.** Film coordinates (x, y) run from the top-left corner of the
//! image, x to the right and y down, in pixel units: pixel (i, j) covers
//! [i, i + 1) × [j, j + 1) and its centre is (i + 0.5, j + 0.5) (Heckbert 1990, "What Are
//! the Coordinates of a Pixel?"; pbrt-v4 §5.1). The shorter image axis spans the field of
//! view, as in pbrt.

use crate::error::SceneError;
use crate::sampling::concentric_disk;
use glam::{Vec2, Vec3};
use whitted_geom::Ray;

/// The projection of a camera.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Projection {
    /// A pinhole: rays from the eye through the image plane.
    Perspective {
        /// The full field of view along the shorter image axis, in degrees.
        fov_degrees: f32,
    },
    /// Parallel rays along the view direction.
    Orthographic {
        /// The world-space extent of the shorter image axis.
        size: f32,
    },
}

/// A camera at `eye` looking at `look_at` with `up` roughly up.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Camera {
    eye: Vec3,
    forward: Vec3,
    right: Vec3,
    up: Vec3,
    projection: Projection,
    /// The screen window [x_min, x_max, y_min, y_max], or `None` for the shorter axis
    /// spanning [−1, 1] (pbrt's `screenwindow`).
    screen: Option<[f32; 4]>,
    /// tan(fov / 2) of a perspective projection, computed once rather than per ray.
    tan_half: f32,
    /// The thin lens, or `None` for a pinhole.
    lens: Option<ThinLens>,
}

/// A thin lens (pbrt-v4 §5.2.3, "The Thin Lens Model and Depth of Field"): camera rays
/// leave a disk of `radius` around the eye, in the image plane's axes, and every ray
/// through one film point meets the others on the plane at `focus_distance` along the
/// view direction, so that only that plane is sharp.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ThinLens {
    /// The lens's radius, in scene units.
    pub radius: f32,
    /// The distance from the eye to the plane in focus, along the view direction.
    pub focus_distance: f32,
}

/// tan(fov / 2) of a perspective projection (0 for an orthographic one).
fn tan_half(projection: Projection) -> f32 {
    match projection {
        Projection::Perspective { fov_degrees } => (0.5 * fov_degrees).to_radians().tan(),
        Projection::Orthographic { .. } => 0.0,
    }
}

impl Camera {
    /// A camera; `up` need not be orthogonal to the view direction.
    ///
    /// # Errors
    /// A non-finite value, `eye` equal to `look_at`, `up` parallel to the view direction,
    /// a field of view outside (0°, 180°) or a non-positive orthographic size.
    pub fn new(eye: Vec3, look_at: Vec3, up: Vec3, projection: Projection) -> Result<Self, SceneError> {
        if !(eye.is_finite() && look_at.is_finite() && up.is_finite()) {
            return Err(SceneError::Camera("eye, look_at and up must be finite".into()));
        }
        let forward = (look_at - eye)
            .try_normalize()
            .ok_or_else(|| SceneError::Camera("eye and look_at must differ".into()))?;
        let right = forward.cross(up).try_normalize().ok_or_else(|| {
            SceneError::Camera("up must not be zero or parallel to the view direction".into())
        })?;
        match projection {
            Projection::Perspective { fov_degrees } if !(fov_degrees > 0.0 && fov_degrees < 180.0) => {
                return Err(SceneError::Camera(format!(
                    "field of view must be between 0 and 180 degrees, got {fov_degrees}"
                )));
            }
            Projection::Orthographic { size } if !(size > 0.0 && size.is_finite()) => {
                return Err(SceneError::Camera(format!("orthographic size must be positive, got {size}")));
            }
            _ => {}
        }
        Ok(Self {
            eye,
            forward,
            right,
            up: right.cross(forward),
            projection,
            screen: None,
            tan_half: tan_half(projection),
            lens: None,
        })
    }

    /// A camera with an explicit frame: image x grows along `right` and image y (up) along
    /// `up`. Unlike [`Camera::new`] the handedness is taken as given, which is what a scene
    /// format with a camera transform (pbrt's left-handed camera space) needs for the
    /// image not to come out mirrored. The vectors are normalised; `up` is made orthogonal
    /// to `forward`.
    ///
    /// # Errors
    /// A non-finite or degenerate frame, or a projection out of range (as in [`Camera::new`]).
    pub fn from_frame(
        eye: Vec3,
        forward: Vec3,
        right: Vec3,
        up: Vec3,
        projection: Projection,
    ) -> Result<Self, SceneError> {
        let probe = Self::new(eye, eye + forward, up, projection)?;
        let forward = probe.forward;
        let right = (right - forward * right.dot(forward)).try_normalize().ok_or_else(|| {
            SceneError::Camera("the camera's right vector is parallel to its view direction".into())
        })?;
        let up = (up - forward * up.dot(forward) - right * up.dot(right))
            .try_normalize()
            .ok_or_else(|| SceneError::Camera("the camera's up vector is degenerate".into()))?;
        Ok(Self {
            eye,
            forward,
            right,
            up,
            projection,
            screen: None,
            tan_half: tan_half(projection),
            lens: None,
        })
    }

    /// Gives the camera a thin lens of `radius` focused at `focus_distance` (a radius of 0
    /// keeps the pinhole).
    ///
    /// # Errors
    /// A negative or non-finite radius, or a focus distance that is not positive and finite.
    pub fn with_lens(mut self, radius: f32, focus_distance: f32) -> Result<Self, SceneError> {
        if !(radius.is_finite() && radius >= 0.0) {
            return Err(SceneError::Camera(format!(
                "the lens radius must be finite and at least 0, got {radius}"
            )));
        }
        if !(focus_distance.is_finite() && focus_distance > 0.0) {
            return Err(SceneError::Camera(format!(
                "the focus distance must be positive and finite, got {focus_distance}"
            )));
        }
        self.lens = (radius > 0.0).then_some(ThinLens { radius, focus_distance });
        Ok(self)
    }

    /// The thin lens, or `None` for a pinhole camera.
    #[must_use]
    pub fn lens(&self) -> Option<ThinLens> {
        self.lens
    }

    /// The camera ray through film point `film` that leaves the lens at the point that
    /// lens sample `u` ∈ [0, 1)² maps to (Shirley & Chiu's concentric map onto the disk):
    /// the pinhole ray of [`Camera::generate_ray`] when the camera has no lens.
    #[must_use]
    pub fn generate_ray_through_lens(&self, film: Vec2, width: u32, height: u32, u: Vec2) -> Ray {
        let pinhole = self.generate_ray(film, width, height);
        match self.lens {
            None => pinhole,
            Some(lens) => self.through_lens(pinhole, lens, u),
        }
    }

    /// The ray through the lens point that `u` maps to, toward where `pinhole` meets the
    /// plane in focus.
    fn through_lens(&self, pinhole: Ray, lens: ThinLens, u: Vec2) -> Ray {
        // Where the pinhole ray meets the plane in focus (pbrt-v4 §5.2.3): every ray
        // through this film point passes there.
        let focus = pinhole.at(lens.focus_distance / pinhole.dir.dot(self.forward));
        let on_lens = lens.radius * concentric_disk(u);
        let origin = pinhole.origin + self.right * on_lens.x + self.up * on_lens.y;
        Ray::new(origin, (focus - origin).normalize())
    }

    /// The camera prepared for the rays of a `width` × `height` image (see [`FilmRays`]).
    #[must_use]
    pub fn film_rays(&self, width: u32, height: u32) -> FilmRays {
        let (w, h) = (width as f32, height as f32);
        // Screen coordinates as affine functions of the film point: s = a + b·film.
        let (ax, bx, ay, by) = match self.screen {
            None => {
                let shorter = w.min(h);
                (-w / shorter, 2.0 / shorter, h / shorter, -2.0 / shorter)
            }
            Some([x0, x1, y0, y1]) => (x0, (x1 - x0) / w, y1, -(y1 - y0) / h),
        };
        let (at0, per_x, per_y) = match self.projection {
            Projection::Perspective { .. } => {
                let (right, up) = (self.right * self.tan_half, self.up * self.tan_half);
                (self.forward + right * ax + up * ay, right * bx, up * by)
            }
            Projection::Orthographic { size } => {
                let (right, up) = (self.right * (0.5 * size), self.up * (0.5 * size));
                (self.eye + right * ax + up * ay, right * bx, up * by)
            }
        };
        FilmRays { camera: *self, at0, per_x, per_y }
    }

    /// Sets the screen window [x_min, x_max, y_min, y_max] that the image spans (in units
    /// of the tangent of half the field of view for a perspective camera, of half the size
    /// for an orthographic one).
    ///
    /// # Errors
    /// A non-finite or empty window.
    pub fn with_screen_window(mut self, window: [f32; 4]) -> Result<Self, SceneError> {
        let [x0, x1, y0, y1] = window;
        if !(window.iter().all(|v| v.is_finite()) && x0 < x1 && y0 < y1) {
            return Err(SceneError::Camera(format!(
                "screen window must be finite with min < max, got {window:?}"
            )));
        }
        self.screen = Some(window);
        Ok(self)
    }

    /// The unit right vector (image x).
    #[must_use]
    pub fn right(&self) -> Vec3 {
        self.right
    }

    /// The unit up vector (image y, up).
    #[must_use]
    pub fn up(&self) -> Vec3 {
        self.up
    }

    /// The eye point.
    #[must_use]
    pub fn eye(&self) -> Vec3 {
        self.eye
    }

    /// The unit view direction.
    #[must_use]
    pub fn forward(&self) -> Vec3 {
        self.forward
    }

    /// The projection.
    #[must_use]
    pub fn projection(&self) -> Projection {
        self.projection
    }

    /// The camera ray through film point `film` (pixel units, see the module docs) of a
    /// `width` × `height` image. Perspective rays have unit directions.
    #[must_use]
    pub fn generate_ray(&self, film: Vec2, width: u32, height: u32) -> Ray {
        let (w, h) = (width as f32, height as f32);
        let (sx, sy) = match self.screen {
            // Screen coordinates: the shorter axis spans [−1, 1], y up.
            None => {
                let shorter = w.min(h);
                ((2.0 * film.x - w) / shorter, (h - 2.0 * film.y) / shorter)
            }
            Some([x0, x1, y0, y1]) => (x0 + (x1 - x0) * film.x / w, y1 - (y1 - y0) * film.y / h),
        };
        match self.projection {
            Projection::Perspective { .. } => {
                let tan_half = self.tan_half;
                let dir = self.forward + self.right * (sx * tan_half) + self.up * (sy * tan_half);
                Ray::new(self.eye, dir.normalize())
            }
            Projection::Orthographic { size } => {
                let half = 0.5 * size;
                Ray::new(self.eye + self.right * (sx * half) + self.up * (sy * half), self.forward)
            }
        }
    }
}

/// A camera prepared for the rays of one image size, as the render loops use it: the
/// film point's pinhole direction (perspective) or origin (orthographic) is one affine map
/// of the film point, at0 + x·per_x + y·per_y, computed once instead of per sample with
/// two divisions (about 4 % of a Cornell box render's instructions, callgrind). The rays
/// are those of [`Camera::generate_ray`] up to rounding (a few ULPs of the direction),
/// except that a perspective pinhole ray's direction is not normalised: every consumer
/// of a camera ray takes a direction of any length (the walks and the primitive tests,
/// the sphere's surface point, the integrator, which normalises where shading needs a
/// unit direction, the environment lookup, the depth AOV as t·|d|, the thin lens), and
/// the square root and division were on the way from each camera sample to its walk
/// (about 5 % of a one-thread Cornell box render, 15 alternating rounds).
#[derive(Clone, Copy, Debug)]
pub struct FilmRays {
    camera: Camera,
    at0: Vec3,
    per_x: Vec3,
    per_y: Vec3,
}

impl FilmRays {
    /// The pinhole ray through film point `film` (pixel units).
    #[inline]
    #[must_use]
    pub fn pinhole(&self, film: Vec2) -> Ray {
        let at = self.at0 + self.per_x * film.x + self.per_y * film.y;
        match self.camera.projection {
            // Not normalised (see the type's documentation).
            Projection::Perspective { .. } => Ray::new(self.camera.eye, at),
            Projection::Orthographic { .. } => Ray::new(at, self.camera.forward),
        }
    }

    /// The ray of one camera sample through film point `film`: the pinhole ray, or with a
    /// thin lens the ray through the lens point `lens_sample()` maps to. The lens sample
    /// is drawn only for a lens, so a pinhole's random streams, and its images, do not
    /// change. The renderer and the AOVs' image both take their rays here.
    #[inline]
    #[must_use]
    pub fn sample_ray(&self, film: Vec2, lens_sample: impl FnOnce() -> Vec2) -> Ray {
        let pinhole = self.pinhole(film);
        match self.camera.lens {
            None => pinhole,
            Some(lens) => self.camera.through_lens(pinhole, lens, lens_sample()),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn cam(p: Projection) -> Camera {
        Camera::new(Vec3::new(0.0, 0.0, 5.0), Vec3::ZERO, Vec3::Y, p).unwrap()
    }

    #[test]
    fn a_thin_lens_focuses_every_ray_of_a_film_point_on_its_focal_plane() {
        for projection in
            [Projection::Perspective { fov_degrees: 40.0 }, Projection::Orthographic { size: 3.0 }]
        {
            let pinhole = cam(projection);
            let lens = pinhole.with_lens(0.25, 3.0).unwrap();
            assert_eq!(pinhole.with_lens(0.0, 3.0).unwrap().lens(), None);
            for film in [Vec2::new(50.5, 40.5), Vec2::new(3.25, 77.0)] {
                let through = pinhole.generate_ray(film, 100, 80);
                let focus = through.at(3.0 / through.dir.dot(pinhole.forward()));
                let mut origins = Vec::new();
                for u in
                    [Vec2::new(0.1, 0.9), Vec2::new(0.7, 0.2), Vec2::new(0.5, 0.5), Vec2::new(0.99, 0.01)]
                {
                    let r = lens.generate_ray_through_lens(film, 100, 80, u);
                    assert!((r.dir.length() - 1.0).abs() < 1e-5);
                    // The ray leaves the lens disk and passes through the point in focus.
                    let off = r.origin - through.origin;
                    assert!(off.length() <= 0.25 + 1e-6 && off.dot(pinhole.forward()).abs() < 1e-6);
                    let t = (focus - r.origin).dot(r.dir);
                    assert!((r.at(t) - focus).length() < 1e-4, "{projection:?} {film} {u}");
                    origins.push(r.origin);
                }
                assert!(origins.windows(2).all(|w| w[0] != w[1]), "the lens samples move the origin");
                // Without a lens, the lens sample is ignored.
                assert_eq!(pinhole.generate_ray_through_lens(film, 100, 80, Vec2::new(0.3, 0.6)), through);
            }
        }
        assert!(cam(Projection::Perspective { fov_degrees: 40.0 }).with_lens(-1.0, 3.0).is_err());
        assert!(cam(Projection::Perspective { fov_degrees: 40.0 }).with_lens(0.1, 0.0).is_err());
        assert!(cam(Projection::Perspective { fov_degrees: 40.0 }).with_lens(f32::NAN, 1.0).is_err());
    }

    #[test]
    fn prepared_film_rays_are_the_camera_rays_up_to_rounding() {
        let perspective = Projection::Perspective { fov_degrees: 40.0 };
        let orthographic = Projection::Orthographic { size: 3.0 };
        let screen = [-0.7f32, 1.3, -0.4, 0.9];
        let cameras = [
            cam(perspective),
            cam(orthographic),
            cam(perspective).with_screen_window(screen).unwrap(),
            cam(orthographic).with_screen_window(screen).unwrap(),
            cam(perspective).with_lens(0.2, 4.0).unwrap(),
        ];
        for camera in cameras {
            for (w, h) in [(64u32, 48u32), (31, 77)] {
                let rays = camera.film_rays(w, h);
                for i in 0..200 {
                    let film = Vec2::new(
                        (i * 37 % 1000) as f32 / 1000.0 * w as f32,
                        (i * 91 % 1000) as f32 / 1000.0 * h as f32,
                    );
                    let u = Vec2::new((i % 13) as f32 / 13.0, (i % 7) as f32 / 7.0);
                    let (a, b) =
                        (camera.generate_ray_through_lens(film, w, h, u), rays.sample_ray(film, || u));
                    let close = |x: Vec3, y: Vec3| {
                        (x - y).abs().max_element() <= 4e-6 * y.abs().max_element().max(1.0)
                    };
                    // The film rays' pinhole directions are not normalised.
                    assert!(
                        close(a.origin, b.origin) && close(a.dir, b.dir.normalize()),
                        "{camera:?} at {film}: {a:?} against {b:?}"
                    );
                }
            }
        }
    }

    #[test]
    fn the_concentric_map_covers_the_disk_evenly() {
        // Uniform: of 64² stratified samples, the share inside radius 1/2 is a quarter.
        let n = 64;
        let mut inner = 0;
        for i in 0..n {
            for j in 0..n {
                let p = crate::sampling::concentric_disk(Vec2::new(
                    (i as f32 + 0.5) / n as f32,
                    (j as f32 + 0.5) / n as f32,
                ));
                assert!(p.length() <= 1.0 + 1e-6);
                inner += usize::from(p.length() < 0.5);
            }
        }
        let share = inner as f32 / (n * n) as f32;
        assert!((share - 0.25).abs() < 0.01, "{share}");
    }

    #[test]
    fn centre_pixel_looks_at_the_target_and_axes_are_not_mirrored() {
        let c = cam(Projection::Perspective { fov_degrees: 90.0 });
        let r = c.generate_ray(Vec2::new(50.0, 25.0), 100, 50);
        assert!((r.dir - Vec3::NEG_Z).length() < 1e-6);
        // Right of centre looks to +x, above centre to +y (camera looking down −z).
        assert!(c.generate_ray(Vec2::new(99.0, 25.0), 100, 50).dir.x > 0.0);
        assert!(c.generate_ray(Vec2::new(50.0, 0.0), 100, 50).dir.y > 0.0);
    }

    #[test]
    fn field_of_view_spans_the_shorter_axis() {
        let c = cam(Projection::Perspective { fov_degrees: 90.0 });
        // Landscape: the top edge of the image is 45° up.
        let top = c.generate_ray(Vec2::new(50.0, 0.0), 100, 50).dir;
        assert!((top.y / -top.z - 1.0).abs() < 1e-5);
        // Portrait: the left edge is 45° left.
        let left = c.generate_ray(Vec2::new(0.0, 50.0), 50, 100).dir;
        assert!((left.x / left.z - 1.0).abs() < 1e-5);
    }

    #[test]
    fn orthographic_rays_are_parallel() {
        let c = cam(Projection::Orthographic { size: 4.0 });
        let a = c.generate_ray(Vec2::new(0.0, 0.0), 20, 10);
        let b = c.generate_ray(Vec2::new(20.0, 10.0), 20, 10);
        assert_eq!(a.dir, b.dir);
        assert!((a.origin - Vec3::new(-4.0, 2.0, 5.0)).length() < 1e-5, "{}", a.origin);
        assert!((b.origin - Vec3::new(4.0, -2.0, 5.0)).length() < 1e-5);
    }

    #[test]
    fn an_explicit_frame_keeps_its_handedness() {
        let p = Projection::Perspective { fov_degrees: 90.0 };
        // A left-handed frame: right is −x while looking down −z with y up.
        let c = Camera::from_frame(Vec3::new(0.0, 0.0, 5.0), Vec3::NEG_Z, Vec3::NEG_X, Vec3::Y, p).unwrap();
        assert!(c.generate_ray(Vec2::new(99.0, 25.0), 100, 50).dir.x < 0.0, "image right looks along −x");
        // A screen window picks the quarter of the view to the upper right.
        let c = cam(p).with_screen_window([0.0, 1.0, 0.0, 1.0]).unwrap();
        let r = c.generate_ray(Vec2::new(0.0, 50.0), 100, 50);
        assert!(
            r.dir.x.abs() < 1e-6 && r.dir.y.abs() < 1e-6,
            "the bottom-left corner is the centre of the view"
        );
        assert!(cam(p).with_screen_window([1.0, 0.0, 0.0, 1.0]).is_err());
    }

    #[test]
    fn bad_cameras_are_refused() {
        let p = Projection::Perspective { fov_degrees: 60.0 };
        assert!(Camera::new(Vec3::ZERO, Vec3::ZERO, Vec3::Y, p).is_err());
        assert!(Camera::new(Vec3::ZERO, Vec3::Y, Vec3::Y, p).is_err());
        assert!(Camera::new(Vec3::NAN, Vec3::Z, Vec3::Y, p).is_err());
        assert!(
            Camera::new(Vec3::ZERO, Vec3::Z, Vec3::Y, Projection::Perspective { fov_degrees: 180.0 })
                .is_err()
        );
        assert!(Camera::new(Vec3::ZERO, Vec3::Z, Vec3::Y, Projection::Orthographic { size: 0.0 }).is_err());
    }
}
