//! The build settings [`BuildParams::set`] accepts, with their ranges and meaning, and
//! each one's current value: what `whitted info --params` and the `--param` errors list.

use crate::{BuildParams, ParamError};

/// One build setting.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct ParamInfo {
    /// The name, `structure.field`.
    pub name: &'static str,
    /// The values accepted.
    pub values: &'static str,
    /// What it changes.
    pub meaning: &'static str,
}

const fn p(name: &'static str, values: &'static str, meaning: &'static str) -> ParamInfo {
    ParamInfo { name, values, meaning }
}

/// One `name=value` of [`BuildParams::set`], read by the `set` of its structure's
/// parameters; its errors name the setting and the values [`PARAMS`] gives for it.
pub(crate) struct ParamValue<'a> {
    name: &'a str,
    value: &'a str,
}

impl<'a> ParamValue<'a> {
    pub(crate) fn new(name: &'a str, value: &'a str) -> Self {
        Self { name, value }
    }

    /// The whole name, `structure.field`.
    pub(crate) fn name(&self) -> &'a str {
        self.name
    }

    /// The part of the name before the dot.
    pub(crate) fn structure(&self) -> &'a str {
        self.name.split_once('.').map_or("", |(s, _)| s)
    }

    /// The part of the name after the dot.
    pub(crate) fn field(&self) -> &'a str {
        self.name.split_once('.').map_or("", |(_, f)| f)
    }

    /// The value, trimmed.
    pub(crate) fn value(&self) -> &'a str {
        self.value
    }

    /// `e` prefixed by the setting's name.
    pub(crate) fn named(&self, e: ParamError) -> ParamError {
        ParamError(format!("{}: {e}", self.name))
    }

    /// The value is not one the setting takes.
    pub(crate) fn bad(&self) -> ParamError {
        let expected = PARAMS.iter().find(|p| p.name == self.name).map_or("", |p| p.values);
        ParamError(format!("{}: cannot use \"{}\" (expected {expected})", self.name, self.value))
    }

    /// A finite number ≥ `lo`.
    pub(crate) fn float(&self, lo: f32) -> Result<f32, ParamError> {
        self.value.parse::<f32>().ok().filter(|v| v.is_finite() && *v >= lo).ok_or_else(|| self.bad())
    }

    /// An integer in `lo..=hi`.
    pub(crate) fn int(&self, lo: usize, hi: usize) -> Result<usize, ParamError> {
        self.value.parse::<usize>().ok().filter(|v| (lo..=hi).contains(v)).ok_or_else(|| self.bad())
    }

    /// `true` or `false`.
    pub(crate) fn bool(&self) -> Result<bool, ParamError> {
        self.value.parse::<bool>().map_err(|_| self.bad())
    }
}

/// The element of `all` whose `name` is `s`; else an error listing the `expected` names.
pub(crate) fn by_name<T: Copy>(
    all: &[T],
    name: fn(T) -> &'static str,
    s: &str,
    expected: &str,
) -> Result<T, ParamError> {
    all.iter()
        .copied()
        .find(|&k| name(k) == s)
        .ok_or_else(|| ParamError(format!("expected {expected}, found \"{s}\"")))
}

/// Every build setting, in the order `docs/accel.md` lists them.
pub const PARAMS: &[ParamInfo] = &[
    p(
        "bvh.split",
        "sah, middle or equal",
        "how a BVH node is split: binned SAH, the middle of the largest axis, or equal counts",
    ),
    p("bvh.bins", "2 to 32", "SAH bins per axis"),
    p("bvh.t_trav", "a number ≥ 0", "the SAH cost of visiting a node, relative to t_isect"),
    p("bvh.t_isect", "a number > 0", "the SAH cost of one primitive test"),
    p("bvh.leaf_size", "1 to 1048576", "nodes with at most this many primitives are always leaves"),
    p("bvh.block", "1 to 64", "primitives a leaf tests at once: the SAH charges a leaf ⌈n / block⌉ tests"),
    p("bvh.all_axes", "true or false", "bin on all three axes, or only on the centroids' longest"),
    p(
        "bvh.huge_pages",
        "true or false",
        "write the build's references and binary nodes, and the 8-wide layout's nodes and leaf blocks, into transparent huge pages (Linux)",
    ),
    p(
        "bvh.layout",
        "binary, wide4 or wide8",
        "the tree queries walk: binary nodes, 4-wide or 8-wide SIMD nodes",
    ),
    p(
        "bvh.isa",
        "auto, portable, avx2 or avx512",
        "the instruction set of the 8-wide walks and the build loops (auto: the best this CPU runs)",
    ),
    p("kdtree.t_trav", "a number ≥ 0", "the SAH cost of visiting a node"),
    p("kdtree.t_isect", "a number > 0", "the SAH cost of one 4-triangle block test"),
    p(
        "kdtree.empty_bonus",
        "0 to 1",
        "b_e: the fraction of the cost waived when one side of a split is empty",
    ),
    p(
        "kdtree.empty_min_fraction",
        "0 to 1",
        "the least fraction of a node's extent an empty side must span to earn the bonus",
    ),
    p("kdtree.leaf_size", "1 to 1048576", "nodes with at most this many primitives are always leaves"),
    p("kdtree.max_depth", "auto or 0 to 64", "the depth limit; auto is round(8 + 1.3·log₂ N)"),
    p(
        "kdtree.max_bad_refines",
        "0 to 64",
        "splits along a path that may fail to lower the cost before splitting stops",
    ),
    p(
        "kdtree.max_references_per_primitive",
        "1 to 1024",
        "the bound on primitive references, as a multiple of the primitive count",
    ),
    p("grid.density", "a number ≥ 0.001", "λ: cells per primitive"),
    p("grid.max_resolution", "1 to 4096", "the most cells along one axis"),
    p("grid.max_cells", "1 to 1073741824", "the most cells in all"),
    p(
        "grid.max_references_per_primitive",
        "1 to 4096",
        "the most primitive references, as a multiple of the primitive count (plus a million)",
    ),
    p(
        "grid.levels",
        "1 or 2",
        "1: one uniform grid; 2: a sparse top grid whose cells hold their own grids (Kalojanov et al. 2011)",
    ),
];

/// The names of [`PARAMS`], comma-separated, for messages.
#[must_use]
pub fn param_names() -> String {
    PARAMS.iter().map(|p| p.name).collect::<Vec<_>>().join(", ")
}

impl BuildParams {
    /// The value of setting `name` as [`BuildParams::set`] accepts it (`None` for a name
    /// that is not in [`PARAMS`]).
    #[must_use]
    pub fn get(&self, name: &str) -> Option<String> {
        let (b, k, g) = (&self.bvh, &self.kdtree, &self.grid);
        Some(match name {
            "bvh.split" => b.split.name().into(),
            "bvh.bins" => b.bins.to_string(),
            "bvh.t_trav" => b.t_trav.to_string(),
            "bvh.t_isect" => b.t_isect.to_string(),
            "bvh.leaf_size" => b.leaf_size.to_string(),
            "bvh.block" => b.block.to_string(),
            "bvh.all_axes" => b.all_axes.to_string(),
            "bvh.huge_pages" => b.huge_pages.to_string(),
            "bvh.layout" => b.layout.name().into(),
            "bvh.isa" => b.isa.name().into(),
            "kdtree.t_trav" => k.t_trav.to_string(),
            "kdtree.t_isect" => k.t_isect.to_string(),
            "kdtree.empty_bonus" => k.empty_bonus.to_string(),
            "kdtree.empty_min_fraction" => k.empty_min_fraction.to_string(),
            "kdtree.leaf_size" => k.leaf_size.to_string(),
            "kdtree.max_depth" => k.max_depth.map_or_else(|| "auto".into(), |d| d.to_string()),
            "kdtree.max_bad_refines" => k.max_bad_refines.to_string(),
            "kdtree.max_references_per_primitive" => k.max_references_per_primitive.to_string(),
            "grid.density" => g.density.to_string(),
            "grid.max_resolution" => g.max_resolution.to_string(),
            "grid.max_cells" => g.max_cells.to_string(),
            "grid.max_references_per_primitive" => g.max_references_per_primitive.to_string(),
            "grid.levels" => g.levels.to_string(),
            _ => return None,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::Isa;

    #[test]
    fn every_listed_setting_round_trips_through_set_and_get() {
        for info in PARAMS {
            let mut p = BuildParams::default();
            let value = p.get(info.name).unwrap_or_else(|| panic!("{} has no value", info.name));
            p.set(&format!("{}={value}", info.name)).unwrap_or_else(|e| panic!("{}: {e}", info.name));
            assert_eq!(p.get(info.name), Some(value), "{}", info.name);
        }
        let mut p = BuildParams::default();
        p.set("kdtree.max_depth=7").unwrap();
        assert_eq!(p.get("kdtree.max_depth").as_deref(), Some("7"));
        p.set("bvh.split=middle").unwrap();
        assert_eq!(p.get("bvh.split").as_deref(), Some("middle"));
        p.set("bvh.layout=wide4").unwrap();
        assert_eq!(p.get("bvh.layout").as_deref(), Some("wide4"));
        // The values listed for bvh.isa are every instruction set there is.
        let isa = PARAMS.iter().find(|p| p.name == "bvh.isa").unwrap();
        assert!(Isa::ALL.iter().all(|i| isa.values.contains(i.name())), "{}", isa.values);
    }

    #[test]
    fn every_setting_that_set_accepts_is_listed() {
        // The names are the string patterns of the matches in the `set` of each structure's
        // parameters, under the structure's prefix.
        let sources = [
            ("bvh", include_str!("bvh/mod.rs")),
            ("kdtree", include_str!("kdtree/mod.rs")),
            ("grid", include_str!("grid/mod.rs")),
        ];
        let mut names: Vec<String> = Vec::new();
        for (structure, source) in sources {
            let set = &source[source.find("pub(crate) fn set(").expect("a set of the parameters")..];
            let set = &set[..set.find("\n    }\n").expect("the end of set")];
            names.extend(set.lines().filter_map(|l| {
                let (n, _) = l.trim().strip_prefix('"')?.split_once("\" =>")?;
                Some(format!("{structure}.{n}"))
            }));
        }
        assert!(names.len() >= 17, "{names:?}");
        for n in &names {
            assert!(PARAMS.iter().any(|p| p.name == *n), "{n} is not in PARAMS");
        }
        assert_eq!(names.len(), PARAMS.len(), "{names:?}");
    }

    #[test]
    fn an_unknown_setting_lists_the_valid_names() {
        let e = BuildParams::default().set("bvh.foo=1").unwrap_err().to_string();
        assert!(e.contains("unknown build setting \"bvh.foo\"") && e.contains("bvh.leaf_size"), "{e}");
        assert!(!e.contains("BuildParams::set"), "{e}");
        let e = BuildParams::default().set("bvh.bins=100").unwrap_err().to_string();
        assert_eq!(e, "bvh.bins: cannot use \"100\" (expected 2 to 32)");
    }
}
