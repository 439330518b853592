//! The scene model: camera, film, settings, materials, lights and geometry, and the
//! surface data of a hit.

use crate::camera::{Camera, Projection};
use crate::emitter::TriangleEmitter;
use crate::environment::Environment;
use crate::error::SceneError;
use crate::film::FilmSettings;
use crate::instance::{Instance, Instances, Prototype, TwoLevel};
use crate::light::{Light, PreparedLight};
use crate::material::{Material, MaterialId};
use crate::mesh::Mesh;
use crate::normal_map::{Bitangent, NormalMap};
use crate::surface::MeshSet;

/// The deepest chain of mixes of mixes that [`Scene::shading_material`] follows.
pub const MAX_MIX_DEPTH: u32 = 16;
pub use crate::surface::SurfaceInteraction;
use glam::{Affine3A, Vec2, Vec3};
use std::f32::consts::PI;
use std::sync::Arc;
use whitted_accel::{Accel, AccelKind, BuildParams, Hit, PrimitiveError, PrimitiveSet, build};
use whitted_geom::{Ray, Sphere, TriangleTest};

/// The largest recursion depth accepted.
pub const MAX_DEPTH_LIMIT: u32 = 64;

/// Settings that replace a loaded scene's own: what `whitted render`'s options and the
/// Python `render` keywords override ([`SceneBuilder::apply`]). `None` keeps the scene's.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Overrides {
    /// Samples per pixel.
    pub spp: Option<u32>,
    /// The image's width and height.
    pub size: Option<(u32, u32)>,
    /// The deepest chain of reflection and refraction rays.
    pub max_depth: Option<u32>,
    /// Shadow rays per shading point for every area light.
    pub light_samples: Option<u32>,
    /// The acceleration structure.
    pub accel: Option<AccelKind>,
    /// The ray–triangle test.
    pub triangle_test: Option<TriangleTest>,
    /// The seed of every random stream.
    pub seed: Option<u64>,
    /// Whether instances are copied into world-space meshes instead of being instanced
    /// ([`SceneBuilder::flatten_instances`]).
    pub flatten_instances: Option<bool>,
}

/// How the integrator runs.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RenderSettings {
    /// The deepest chain of reflection and refraction rays (the camera ray is depth 0).
    pub max_depth: u32,
    /// A secondary ray is not traced when its contribution to the pixel, the product of
    /// all reflectances along its path, is below this in every channel.
    pub min_throughput: f32,
    /// Radiance of rays that hit nothing.
    pub background: Vec3,
    /// Ambient radiance, reflected by k_a·k_d everywhere, shadowed or not.
    pub ambient: Vec3,
    /// The acceleration structure to build.
    pub accel: AccelKind,
    /// The ray–triangle test.
    pub triangle_test: TriangleTest,
    /// Seeds every random stream of the render.
    pub seed: u64,
}

impl Default for RenderSettings {
    fn default() -> Self {
        Self {
            max_depth: 5,
            min_throughput: 1e-3,
            background: Vec3::ZERO,
            ambient: Vec3::ZERO,
            accel: AccelKind::Bvh,
            triangle_test: TriangleTest::Watertight,
            seed: 0,
        }
    }
}

impl RenderSettings {
    /// Checks depth, cut-off and colours.
    ///
    /// # Errors
    /// A value out of range.
    pub fn validate(&self) -> Result<(), SceneError> {
        if self.max_depth > MAX_DEPTH_LIMIT {
            return Err(SceneError::Geometry(format!(
                "max depth must be at most {MAX_DEPTH_LIMIT}, got {}",
                self.max_depth
            )));
        }
        if !(self.min_throughput.is_finite() && self.min_throughput >= 0.0) {
            return Err(SceneError::Geometry(format!(
                "min throughput must be finite and non-negative, got {}",
                self.min_throughput
            )));
        }
        for (what, c) in [("background", self.background), ("ambient", self.ambient)] {
            if !(c.is_finite() && c.min_element() >= 0.0) {
                return Err(SceneError::Geometry(format!("{what} must be finite and non-negative, got {c}")));
            }
        }
        Ok(())
    }
}

/// Everything needed to render an image. Build one with [`SceneBuilder`].
#[derive(Clone, Debug)]
pub struct Scene {
    pub(crate) camera: Camera,
    pub(crate) film: FilmSettings,
    pub(crate) settings: RenderSettings,
    lights: Vec<Light>,
    prepared_lights: Vec<PreparedLight>,
    materials: Vec<Material>,
    world: MeshSet,
    sphere_materials: Vec<MaterialId>,
    prims: Arc<PrimitiveSet>,
    instances: Arc<Instances>,
    /// Whether any material is a cut-out (then shadow rays look for holes).
    has_cutouts: bool,
    /// Whether any material is a [`crate::Mix`] (then each hit resolves its material).
    has_mixes: bool,
    /// The environment lights, which rays that leave the scene see.
    environments: Vec<Arc<Environment>>,
}

impl Scene {
    /// The camera.
    #[must_use]
    pub fn camera(&self) -> &Camera {
        &self.camera
    }

    /// Image size and sampling.
    #[must_use]
    pub fn film(&self) -> &FilmSettings {
        &self.film
    }

    /// Integrator settings.
    #[must_use]
    pub fn settings(&self) -> &RenderSettings {
        &self.settings
    }

    /// The lights.
    #[must_use]
    pub fn lights(&self) -> &[Light] {
        &self.lights
    }

    /// The lights prepared for sampling (see [`PreparedLight`]), in the same order.
    #[must_use]
    pub fn prepared_lights(&self) -> &[PreparedLight] {
        &self.prepared_lights
    }

    /// The materials, indexed by [`MaterialId`].
    #[must_use]
    pub fn materials(&self) -> &[Material] {
        &self.materials
    }

    /// The material `id`.
    #[must_use]
    pub fn material(&self, id: MaterialId) -> &Material {
        &self.materials[id.0 as usize]
    }

    /// The meshes, in primitive-id order (not those of instanced objects).
    #[must_use]
    pub fn meshes(&self) -> &[Mesh] {
        &self.world.meshes
    }

    /// How many object instances the scene places (0 when it has none, or when they were
    /// flattened into [`Scene::meshes`]).
    #[must_use]
    pub fn instance_count(&self) -> usize {
        self.instances.instances.len()
    }

    /// The box of everything finite in the scene, instances included.
    #[must_use]
    pub fn bounds(&self) -> whitted_geom::Aabb {
        self.prims.finite_bounds().union(self.instances.bounds())
    }

    /// How many distinct objects the instances place.
    #[must_use]
    pub fn object_count(&self) -> usize {
        self.instances.prototypes.len()
    }

    /// The triangles the instances place: the primitives a flattened scene would add.
    #[must_use]
    pub fn instanced_primitive_count(&self) -> u64 {
        self.instances.instanced_primitives()
    }

    /// The instance that primitive `prim` belongs to, and the triangle's id within its
    /// object; `None` for the world's own primitives.
    #[must_use]
    pub fn instance_of(&self, prim: u32) -> Option<(usize, u32)> {
        if (prim as usize) < self.prims.len() { None } else { self.instances.locate(prim) }
    }

    /// Builds the acceleration structure `kind` over the whole scene: over
    /// [`Scene::primitives`] alone, or, when the scene places instances, the two-level
    /// structure ([`TwoLevel`]) over them and the instances, whose hits carry the
    /// instances' primitive ids (see [`Scene::instance_of`]).
    #[must_use]
    pub fn build_accel(&self, kind: AccelKind, params: &BuildParams) -> Box<dyn Accel> {
        if self.instances.instances.is_empty() {
            build(kind, Arc::clone(&self.prims), params)
        } else {
            Box::new(TwoLevel::new(kind, Arc::clone(&self.prims), Arc::clone(&self.instances), params))
        }
    }

    /// The radiance a ray along `dir` that hits nothing brings back: the background, plus
    /// every environment light's radiance from that direction.
    #[inline]
    #[must_use]
    pub fn background(&self, dir: Vec3) -> Vec3 {
        let mut l = self.settings.background;
        for env in &self.environments {
            l += env.radiance(dir);
        }
        l
    }

    /// Whether any material is a cut-out ([`crate::AlphaMask`]).
    #[must_use]
    pub fn has_cutouts(&self) -> bool {
        self.has_cutouts
    }

    /// Whether any material is a mix of two others.
    #[must_use]
    #[inline(always)]
    pub fn has_mixes(&self) -> bool {
        self.has_mixes
    }

    /// The material that shades a hit of material `material` at (`uv`, `p`), barycentrics
    /// `bary` on primitive `prim`: its own, or, for a mix, the one it chooses there, by a
    /// hash of the hit (primitive and barycentrics) and the mix's depth, so the
    /// choice is the same for any thread count, tile or crop. Mixes of mixes are followed
    /// up to [`MAX_MIX_DEPTH`] deep, then the first material is taken.
    #[must_use]
    #[cold]
    #[inline(never)]
    pub fn shading_material(
        &self,
        material: MaterialId,
        uv: Vec2,
        p: Vec3,
        bary: [f32; 2],
        prim: u32,
    ) -> MaterialId {
        let mut id = material;
        let point = (u64::from(bary[0].to_bits()) << 32) | u64::from(bary[1].to_bits());
        let key = crate::sampling::mix64(point ^ crate::sampling::mix64(u64::from(prim)));
        for depth in 0..MAX_MIX_DEPTH {
            let Some(mix) = &self.material(id).mix else { return id };
            id = mix.choose(uv, p, crate::sampling::mix64(key ^ u64::from(depth)));
        }
        match &self.material(id).mix {
            Some(mix) => mix.materials[0],
            None => id,
        }
    }

    /// The primitive set of the world's own shapes: with instances, [`Scene::build_accel`]
    /// adds them.
    #[must_use]
    pub fn primitives(&self) -> &Arc<PrimitiveSet> {
        &self.prims
    }

    /// The surface data for `hit` of `ray`.
    #[must_use]
    #[inline(always)]
    pub fn interaction(&self, ray: &Ray, hit: &Hit) -> SurfaceInteraction {
        let nt = self.prims.triangle_count() as u32;
        // The world's triangles first (their ids come before every sphere's and instance's,
        // so `instance_of` is `None` for them).
        if hit.prim < nt {
            self.world.interaction(ray, hit)
        } else if let Some((k, local)) = self.instance_of(hit.prim) {
            self.instances.interaction(ray, hit, k, local)
        } else {
            let index = hit.prim - nt;
            let sphere = self.prims.sphere(index);
            let (p, n) = sphere.surface_point(ray, hit.t);
            // u around the y axis, v from the bottom pole (0) to the top (1).
            let uv = Vec2::new(0.5 + n.x.atan2(n.z) / (2.0 * PI), 0.5 + n.y.clamp(-1.0, 1.0).asin() / PI);
            SurfaceInteraction {
                p,
                ng: n,
                ns: n,
                uv,
                uv1: uv,
                colour: Vec3::ONE,
                material: self.sphere_materials[index as usize],
                prim: hit.prim,
            }
        }
    }
}

impl Scene {
    /// ∂p/∂u and ∂p/∂v at the hit `si` of `hit` (for bump mapping): a triangle's from its
    /// uv (its second set's if `second_set`, see [`SurfaceInteraction::uv1`]), a sphere's
    /// analytic (see `bump.rs`).
    #[must_use]
    pub(crate) fn derivatives(&self, hit: &Hit, si: &SurfaceInteraction, second_set: bool) -> [Vec3; 2] {
        let nt = self.prims.triangle_count() as u32;
        if let Some((k, local)) = self.instance_of(hit.prim) {
            self.instances.derivatives(k, local, si.ng, second_set)
        } else if hit.prim < nt {
            self.world.derivatives(hit.prim, si.ng, second_set)
        } else {
            let sphere = self.prims.sphere(hit.prim - nt);
            crate::bump::sphere_derivatives(sphere.radius, si.ng)
        }
    }

    /// The shading normal at `si` (the hit `hit`) under material `mat`: `si.ns` bumped by
    /// the material's bump map, if it has one. The hit and its surface data by value: a
    /// reference to the caller's would make the caller keep them in memory on every path,
    /// this cold one or not (the integrator's hit data went through the stack for it).
    #[must_use]
    #[cold]
    #[inline(never)]
    pub(crate) fn shading_normal(&self, mat: &Material, hit: Hit, si: SurfaceInteraction) -> Vec3 {
        // A normal map, else a displacement (pbrt-v4's `SurfaceInteraction::GetBSDF`,
        // src/pbrt/interaction.cpp: `if (normalMap) NormalMap(...) else BumpMap(...)`).
        match (&mat.normal_map, &mat.bump) {
            (Some(map), _) => {
                let (tangent, sign) = self.tangent(map, &hit, &si);
                crate::normal_map::mapped_normal(map, &si, tangent, sign)
            }
            (None, Some(displacement)) => {
                let [dpdu, dpdv] = self.derivatives(&hit, &si, false);
                crate::bump::bumped_normal(displacement, &si, dpdu, dpdv)
            }
            (None, None) => si.ns,
        }
    }

    /// The tangent and bitangent sign of normal map `map` at `si` (the hit `hit`): the
    /// mesh's own (glTF `TANGENT`, or the MikkTSpace tangents [`SceneBuilder::build`]
    /// computed) where it has them, else ∂p/∂u of the map's coordinates
    /// and, for a [`Bitangent::Handed`] map, the handedness of the uv mapping at the
    /// shading normal (see `normal_map.rs`); a pbrt map's sign is always +1.
    fn tangent(&self, map: &NormalMap, hit: &Hit, si: &SurfaceInteraction) -> (Vec3, f32) {
        if map.bitangent == Bitangent::NormalCrossTangent {
            let [dpdu, _] = map.map_derivatives(self.derivatives(hit, si, map.second_set));
            return (dpdu, 1.0);
        }
        let nt = self.prims.triangle_count() as u32;
        let own = if let Some((k, local)) = self.instance_of(hit.prim) {
            self.instances.tangent(k, local, hit.u, hit.v)
        } else if hit.prim < nt {
            self.world.tangent(hit.prim, hit.u, hit.v)
        } else {
            None
        };
        own.unwrap_or_else(|| {
            let [dpdu, dpdv] = map.map_derivatives(self.derivatives(hit, si, map.second_set));
            (dpdu, crate::normal_map::handedness(si.ns, dpdu, dpdv))
        })
    }
}

/// Assembles a [`Scene`] piece by piece.
///
/// ```
/// use whitted_render::{Light, Material, SceneBuilder};
/// use whitted_geom::{Sphere, Vec3};
///
/// let mut b = SceneBuilder::new();
/// let glass = b.add_material(Material::glass("glass", 1.5));
/// b.add_sphere(Sphere::new(Vec3::ZERO, 1.0), glass).unwrap();
/// b.add_light(Light::Point { position: Vec3::new(0.0, 5.0, 5.0), intensity: Vec3::splat(50.0) }).unwrap();
/// let scene = b.build().unwrap();
/// assert_eq!(scene.primitives().len(), 1);
/// ```
#[derive(Clone, Debug)]
pub struct SceneBuilder {
    camera: Camera,
    /// Image size and sampling.
    pub film: FilmSettings,
    /// Integrator settings.
    pub settings: RenderSettings,
    lights: Vec<Light>,
    materials: Vec<Material>,
    meshes: Vec<Mesh>,
    spheres: Vec<(Sphere, MaterialId)>,
    prototypes: Vec<Vec<Mesh>>,
    instances: Vec<(u32, Affine3A)>,
    /// Whether [`SceneBuilder::build`] copies each instance's meshes into the world under
    /// its transform (one flat structure, for comparison) instead of instancing them.
    pub flatten_instances: bool,
}

/// An object that instances place, from [`SceneBuilder::add_prototype`].
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct PrototypeId(pub u32);

impl Default for SceneBuilder {
    fn default() -> Self {
        Self::new()
    }
}

impl SceneBuilder {
    /// An empty scene seen by a camera at (0, 0, 5) looking at the origin with a 45° field of view.
    #[must_use]
    pub fn new() -> Self {
        let camera = Camera::new(
            Vec3::new(0.0, 0.0, 5.0),
            Vec3::ZERO,
            Vec3::Y,
            Projection::Perspective { fov_degrees: 45.0 },
        );
        Self {
            camera: camera.unwrap_or_else(|_| unreachable!("the default camera is valid")),
            film: FilmSettings::default(),
            settings: RenderSettings::default(),
            lights: Vec::new(),
            materials: Vec::new(),
            meshes: Vec::new(),
            spheres: Vec::new(),
            prototypes: Vec::new(),
            instances: Vec::new(),
            flatten_instances: false,
        }
    }

    /// Sets the camera.
    pub fn set_camera(&mut self, camera: Camera) {
        self.camera = camera;
    }

    /// Adds a material and returns its id.
    pub fn add_material(&mut self, material: Material) -> MaterialId {
        self.materials.push(material);
        MaterialId(self.materials.len() as u32 - 1)
    }

    /// The materials added so far.
    #[must_use]
    pub fn materials(&self) -> &[Material] {
        &self.materials
    }

    /// The lights added so far.
    #[must_use]
    pub fn lights(&self) -> &[Light] {
        &self.lights
    }

    fn check_material(&self, id: MaterialId) -> Result<(), SceneError> {
        if (id.0 as usize) < self.materials.len() {
            Ok(())
        } else {
            Err(SceneError::Material(format!("material id {} is not defined", id.0)))
        }
    }

    /// Adds a mesh.
    ///
    /// # Errors
    /// An inconsistent mesh or an unknown material id.
    pub fn add_mesh(&mut self, mesh: Mesh) -> Result<(), SceneError> {
        mesh.validate()?;
        for &m in &mesh.materials {
            self.check_material(m)?;
        }
        self.meshes.push(mesh);
        Ok(())
    }

    /// Adds an object that instances place: `meshes` in object space, held once however
    /// many instances there are ([`SceneBuilder::add_instance`]).
    ///
    /// # Errors
    /// An inconsistent mesh or an unknown material id.
    pub fn add_prototype(&mut self, meshes: Vec<Mesh>) -> Result<PrototypeId, SceneError> {
        for mesh in &meshes {
            mesh.validate()?;
            for &m in &mesh.materials {
                self.check_material(m)?;
            }
        }
        self.prototypes.push(meshes);
        Ok(PrototypeId(self.prototypes.len() as u32 - 1))
    }

    /// Places `object` in the world under `world_from_object`.
    ///
    /// # Errors
    /// An unknown object, or a transform that is not finite or not invertible.
    pub fn add_instance(
        &mut self,
        object: PrototypeId,
        world_from_object: Affine3A,
    ) -> Result<(), SceneError> {
        if object.0 as usize >= self.prototypes.len() {
            return Err(SceneError::Geometry(format!("object {} is not defined", object.0)));
        }
        if Instance::new(world_from_object, object.0, 0).is_none() {
            return Err(SceneError::Geometry(format!(
                "an instance's transform must be finite and invertible, got {world_from_object:?}"
            )));
        }
        self.instances.push((object.0, world_from_object));
        Ok(())
    }

    /// The triangles the instances added so far place (what flattening them would add).
    #[must_use]
    pub fn instanced_triangle_count(&self) -> u64 {
        let per: Vec<u64> =
            self.prototypes.iter().map(|m| m.iter().map(|m| m.indices.len() as u64).sum()).collect();
        self.instances.iter().map(|(p, _)| per[*p as usize]).sum()
    }

    /// The primitives the built scene's structures will hold: the world's own triangles
    /// and spheres, then with [`SceneBuilder::flatten_instances`] every instance's copies,
    /// else each object's triangles once and one entry per instance (for the memory
    /// estimate made before anything is built).
    #[must_use]
    pub fn structure_primitive_count(&self) -> u64 {
        let own: u64 =
            self.meshes.iter().map(|m| m.indices.len() as u64).sum::<u64>() + self.spheres.len() as u64;
        let objects: u64 = self.prototypes.iter().flatten().map(|m| m.indices.len() as u64).sum();
        own + if self.flatten_instances {
            self.instanced_triangle_count()
        } else {
            objects + self.instances.len() as u64
        }
    }

    /// Adds a sphere.
    ///
    /// # Errors
    /// An unknown material id. (A sphere with a non-finite centre or radius is kept and
    /// dropped by the acceleration structures, which count it.)
    pub fn add_sphere(&mut self, sphere: Sphere, material: MaterialId) -> Result<(), SceneError> {
        self.check_material(material)?;
        self.spheres.push((sphere, material));
        Ok(())
    }

    /// Adds a light that has no geometry of its own (area lights are invisible this way;
    /// see [`SceneBuilder::add_visible_area_light`]).
    ///
    /// # Errors
    /// A light with values out of range.
    pub fn add_light(&mut self, light: Light) -> Result<(), SceneError> {
        light.validate()?;
        self.lights.push(light);
        Ok(())
    }

    /// Adds an area light together with an emitting surface where it is, so the light is
    /// seen by camera rays and in mirrors. Other lights are the same as
    /// [`SceneBuilder::add_light`].
    ///
    /// # Errors
    /// A light with values out of range.
    pub fn add_visible_area_light(&mut self, light: Light) -> Result<(), SceneError> {
        light.validate()?;
        match &light {
            Light::Rect { corner, edge_u, edge_v, radiance, .. } => {
                let m = self.add_material(Material::emitter("area light", *radiance));
                self.meshes.push(Mesh::quad(*corner, *edge_u, *edge_v, m));
            }
            Light::Sphere { sphere, radiance, .. } => {
                let m = self.add_material(Material::emitter("area light", *radiance));
                self.spheres.push((*sphere, m));
            }
            _ => {}
        }
        self.lights.push(light);
        Ok(())
    }

    /// Adds `mesh` as a surface emitting `radiance` from its front faces (or from both
    /// sides, if `two_sided`), seen by camera rays and in mirrors, together with the
    /// light that samples it uniformly in area with `samples` shadow rays per shading
    /// point ([`Light::Triangles`]). The mesh's own materials are replaced by the
    /// emitter's. Nothing is added when an error is returned.
    ///
    /// # Errors
    /// An inconsistent mesh, one without area, a bad radiance or a sample count outside
    /// 1 ..= 4096.
    pub fn add_emitting_mesh(
        &mut self,
        mut mesh: Mesh,
        radiance: Vec3,
        two_sided: bool,
        samples: u32,
    ) -> Result<(), SceneError> {
        let emitter = TriangleEmitter::from_mesh(&mesh, radiance, two_sided)?;
        let light = Light::Triangles { emitter: Arc::new(emitter), samples };
        light.validate()?;
        let emits = Material { emission_two_sided: two_sided, ..Material::emitter("area light", radiance) };
        mesh.materials = vec![self.add_material(emits)];
        self.meshes.push(mesh);
        self.lights.push(light);
        Ok(())
    }

    /// Applies `o`: each setting given there replaces the scene's own.
    ///
    /// # Errors
    /// A light sample count that a light does not accept.
    pub fn apply(&mut self, o: &Overrides) -> Result<(), SceneError> {
        if let Some(spp) = o.spp {
            self.film.samples_per_pixel = spp;
        }
        if let Some((w, h)) = o.size {
            (self.film.width, self.film.height) = (w, h);
        }
        if let Some(d) = o.max_depth {
            self.settings.max_depth = d;
        }
        if let Some(n) = o.light_samples {
            self.set_light_samples(n)?;
        }
        if let Some(k) = o.accel {
            self.settings.accel = k;
        }
        if let Some(t) = o.triangle_test {
            self.settings.triangle_test = t;
        }
        if let Some(seed) = o.seed {
            self.settings.seed = seed;
        }
        if let Some(f) = o.flatten_instances {
            self.flatten_instances = f;
        }
        Ok(())
    }

    /// Gives every area light `n` shadow rays per shading point, whatever the scene said
    /// (for previews, and for comparisons at equal work).
    ///
    /// # Errors
    /// `n` outside 1 ..= 4096; the lights are left as they were.
    pub fn set_light_samples(&mut self, n: u32) -> Result<(), SceneError> {
        for light in &mut self.lights {
            let mut l = light.clone();
            l.set_sample_count(n);
            l.validate()?;
            *light = l;
        }
        Ok(())
    }

    /// Validates everything and builds the primitive set: the triangles of all meshes in
    /// the order they were added, then the spheres.
    ///
    /// # Errors
    /// The first problem found.
    pub fn build(mut self) -> Result<Scene, SceneError> {
        self.film.validate()?;
        self.settings.validate()?;
        for m in &self.materials {
            m.validate()?;
        }
        self.add_tangents()?;
        if self.flatten_instances {
            self.flatten();
        }
        let mut prims = PrimitiveSet::new(self.settings.triangle_test);
        let world = MeshSet::new(std::mem::take(&mut self.meshes), &mut prims)?;
        let mut sphere_materials = Vec::with_capacity(self.spheres.len());
        for (s, m) in &self.spheres {
            prims.add_sphere(*s)?;
            sphere_materials.push(*m);
        }
        let instances = self.instances(prims.len())?;
        let has_cutouts = self.materials.iter().any(|m| m.alpha_mask.is_some());
        let has_mixes = self.materials.iter().any(|m| m.mix.is_some());
        for m in &self.materials {
            if let Some(mix) = &m.mix
                && let Some(bad) = mix.materials.iter().find(|id| id.0 as usize >= self.materials.len())
            {
                return Err(SceneError::Material(format!(
                    "{}: mix of material {} of {}",
                    m.name,
                    bad.0,
                    self.materials.len()
                )));
            }
        }
        let environments = self
            .lights
            .iter()
            .filter_map(|l| match l {
                Light::Environment { map, .. } => Some(Arc::clone(map)),
                _ => None,
            })
            .collect();
        Ok(Scene {
            camera: self.camera,
            film: self.film,
            settings: self.settings,
            prepared_lights: self.lights.iter().cloned().map(PreparedLight::new).collect(),
            lights: self.lights,
            materials: self.materials,
            world,
            sphere_materials,
            prims: Arc::new(prims),
            instances: Arc::new(instances),
            has_cutouts,
            has_mixes,
            environments,
        })
    }

    /// Gives every mesh (of the world and of the instanced objects, in object space) that
    /// a glTF-style normal map ([`Bitangent::Handed`]) shades and that has normals and uv
    /// but no tangents its per-vertex MikkTSpace tangents (glTF 2.0 spec, §3.7.2.1; see
    /// `tangents.rs`). pbrt's maps ([`Bitangent::NormalCrossTangent`]) keep pbrt-v4's
    /// per-triangle ∂p/∂u, as pbrt-v4 does for a mesh without `S`.
    fn add_tangents(&mut self) -> Result<(), SceneError> {
        let maps: Vec<Option<crate::tangents::MapCoords>> = self
            .materials
            .iter()
            .map(|m| {
                let map = m.normal_map.as_ref().filter(|n| n.bitangent == Bitangent::Handed)?;
                Some(crate::tangents::MapCoords {
                    uv_from_surface: map.uv_from_surface,
                    second_set: map.second_set,
                })
            })
            .collect();
        for mesh in self.meshes.iter_mut().chain(self.prototypes.iter_mut().flatten()) {
            if crate::tangents::needs_tangents(mesh, &maps) {
                crate::tangents::add_mikktspace_tangents(mesh, &maps)?;
            }
        }
        Ok(())
    }

    /// Copies every instance's meshes into the world under its transform, in instance
    /// order, and drops the instances.
    fn flatten(&mut self) {
        for (p, world_from_object) in std::mem::take(&mut self.instances) {
            for mesh in &self.prototypes[p as usize] {
                let mut m = mesh.clone();
                m.transform(&world_from_object);
                self.meshes.push(m);
            }
        }
        self.prototypes.clear();
    }

    /// The prototypes' primitive sets and the instances, whose ids start at `first`.
    fn instances(&self, first: usize) -> Result<Instances, SceneError> {
        let mut prototypes = Vec::with_capacity(self.prototypes.len());
        for meshes in &self.prototypes {
            let mut prims = PrimitiveSet::new(self.settings.triangle_test);
            let set = MeshSet::new(meshes.clone(), &mut prims)?;
            prototypes.push(Prototype::new(set, prims));
        }
        let mut next = first as u64;
        let mut instances = Vec::with_capacity(self.instances.len());
        for &(p, world_from_object) in &self.instances {
            let first_prim = u32::try_from(next).map_err(|_| PrimitiveError::TooMany)?;
            next += prototypes[p as usize].prims.len() as u64;
            let inst = Instance::new(world_from_object, p, first_prim)
                .ok_or_else(|| SceneError::Geometry("an instance's transform is not invertible".into()))?;
            instances.push(inst);
        }
        if next > u64::from(u32::MAX - 1) {
            return Err(PrimitiveError::TooMany.into());
        }
        Ok(Instances { prototypes, instances })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use whitted_accel::{Accel, BruteForce};

    fn two_meshes_and_a_sphere() -> Scene {
        let mut b = SceneBuilder::new();
        let red = b.add_material(Material::matte("red", Vec3::X));
        let green = b.add_material(Material::matte("green", Vec3::Y));
        b.add_mesh(Mesh::quad(
            Vec3::new(-1.0, -1.0, 0.0),
            Vec3::new(2.0, 0.0, 0.0),
            Vec3::new(0.0, 2.0, 0.0),
            red,
        ))
        .unwrap();
        let mut m = Mesh::quad(
            Vec3::new(-1.0, -1.0, -2.0),
            Vec3::new(2.0, 0.0, 0.0),
            Vec3::new(0.0, 2.0, 0.0),
            green,
        );
        m.normals = vec![Vec3::NEG_Z; 4];
        b.add_mesh(m).unwrap();
        b.add_sphere(Sphere::new(Vec3::new(0.0, 0.0, -10.0), 1.0), green).unwrap();
        b.build().unwrap()
    }

    #[test]
    fn a_sinusoidal_bump_map_tilts_a_planes_normals_by_its_slope() {
        use crate::texture::{Image, Texture};
        // h(s) = A·sin 2πs sampled at 1024 texel centres, repeated 3 times along u; the
        // plane z = 0 spans x ∈ [0, 4] as u ∈ [0, 1], so ∂p/∂u = 4x and the height field
        // over x is z = A·sin(2π·3x/4).
        let a = 0.05;
        let texels = (0..1024)
            .map(|i| Vec3::splat(a * (std::f32::consts::TAU * (i as f32 + 0.5) / 1024.0).sin()))
            .collect();
        let image = Arc::new(Image::new(1024, 1, texels).unwrap());
        let mut b = SceneBuilder::new();
        let bumpy = Material {
            bump: Some(Texture::Image { image, tint: Vec3::ONE, scale: Vec2::new(3.0, 1.0) }),
            ..Material::matte("bumpy", Vec3::ONE)
        };
        let id = b.add_material(bumpy);
        b.add_mesh(Mesh::quad(Vec3::ZERO, Vec3::new(4.0, 0.0, 0.0), Vec3::new(0.0, 2.0, 0.0), id)).unwrap();
        let s = b.build().unwrap();
        let accel = BruteForce::new(s.primitives().clone());
        for x in [0.1f32, 0.5, 1.3, 2.2, 3.9] {
            let r = Ray::new(Vec3::new(x, 0.7, 5.0), Vec3::NEG_Z);
            let hit = accel.closest_hit(&r).unwrap();
            let si = s.interaction(&r, &hit);
            let n = s.shading_normal(s.material(si.material), hit, si);
            // The height field's normal, from its derivative dz/dx = A·(3·2π/4)·cos(2π·3x/4).
            let w = 3.0 * std::f32::consts::TAU / 4.0;
            let slope = a * w * (w * x).cos();
            let expected = Vec3::new(-slope, 0.0, 1.0).normalize();
            assert!((n - expected).length() < 0.01 * slope.abs() + 1e-3, "x = {x}: {n} against {expected}");
        }
        // A material without a bump map keeps the interpolated normal.
        let t = two_meshes_and_a_sphere();
        let r = Ray::new(Vec3::new(0.5, 0.5, 5.0), Vec3::NEG_Z);
        let hit = BruteForce::new(t.primitives().clone()).closest_hit(&r).unwrap();
        let si = t.interaction(&r, &hit);
        assert_eq!(t.shading_normal(t.material(si.material), hit, si), si.ns);
    }

    #[test]
    fn interactions_find_their_mesh_material_and_uv() {
        let s = two_meshes_and_a_sphere();
        let accel = BruteForce::new(s.primitives().clone());
        let r = Ray::new(Vec3::new(0.5, 0.5, 5.0), Vec3::NEG_Z);
        let hit = accel.closest_hit(&r).unwrap();
        let si = s.interaction(&r, &hit);
        assert_eq!(si.material, MaterialId(0));
        assert!((si.p - Vec3::new(0.5, 0.5, 0.0)).length() < 1e-6);
        assert!((si.uv - Vec2::new(0.75, 0.75)).length() < 1e-6, "{}", si.uv);
        assert_eq!(si.ng, Vec3::Z);

        // Second mesh: the vertex normals face −z, so the front face is −z.
        let r = Ray::with_interval(Vec3::new(0.5, 0.5, 5.0), Vec3::NEG_Z, 5.5, f32::INFINITY);
        let si = s.interaction(&r, &accel.closest_hit(&r).unwrap());
        assert_eq!((si.material, si.ng, si.ns), (MaterialId(1), Vec3::NEG_Z, Vec3::NEG_Z));

        // The sphere comes after all triangles.
        let r = Ray::new(Vec3::new(0.0, 0.0, -5.0), Vec3::NEG_Z);
        let hit = accel.closest_hit(&r).unwrap();
        assert_eq!(hit.prim, 4);
        let si = s.interaction(&r, &hit);
        assert!((si.p - Vec3::new(0.0, 0.0, -9.0)).length() < 1e-5 && si.ng == Vec3::Z);
    }

    #[test]
    fn unknown_materials_and_bad_settings_are_refused() {
        let mut b = SceneBuilder::new();
        assert!(b.add_sphere(Sphere::new(Vec3::ZERO, 1.0), MaterialId(3)).is_err());
        b.settings.max_depth = 1000;
        assert!(b.clone().build().is_err());
        b.settings.max_depth = 5;
        b.film.width = 0;
        assert!(b.build().is_err());
    }
}
