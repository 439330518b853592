//! What the pbrt-v4 reader handles, as one table: every statement, every kind of the
//! statements that take one, and every parameter the reader looks at, with what it does
//! with it. The reader checks itself against the table (each parameter a statement reader
//! asks for must be listed, `unlisted`), `docs/pbrt.md` holds the table as
//! [`markdown`] writes it, and the tests below check both: a scene made of every row
//! reads without an unlisted or unused parameter, and the document's copy is current.
//! `cargo run -p whitted-formats --example pbrt-coverage` rewrites the document's copy.

use super::params::Params;

/// What the reader does with a statement, a kind or a parameter.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum Status {
    /// Read and applied (see `docs/pbrt.md` for how).
    Read,
    /// Read and not applied, without a warning: it cannot change a Whitted image (a
    /// sampler's seed, a pixel filter's second radius), or it has no equivalent yet.
    NoEffect,
    /// Read and not applied, with a warning (once per kind of thing).
    Warned,
    /// Read past as a whole, with a warning (a whole statement or kind).
    Ignored,
}

impl Status {
    const fn text(self) -> &'static str {
        match self {
            Self::Read => "read",
            Self::NoEffect => "read, no effect (no warning)",
            Self::Warned => "not applied, with a warning",
            Self::Ignored => "ignored, with a warning",
        }
    }
}

/// One row: `kind` is `None` for a statement without one, `*` for parameters every kind
/// of the statement reads; `decl` (`"float fov"`) is empty for the statement or kind
/// itself. `sample` is the text a test scene gives it: the statement's arguments, or the
/// parameter's value; `None` when the test scene leaves it out: it needs a file
/// (`Include`, a PLY or an image), or names materials made after it (`mix`), or another
/// row's parameter overrides it (a conductor's
/// `reflectance` its `eta` and `k`, `roughness` `uroughness` and `vroughness`, `uv` `st`).
#[derive(Clone, Copy, Debug)]
pub(crate) struct Row {
    pub(crate) statement: &'static str,
    pub(crate) kind: Option<&'static str>,
    pub(crate) decl: &'static str,
    #[cfg_attr(not(test), expect(dead_code, reason = "only the test scene states the samples"))]
    pub(crate) sample: Option<&'static str>,
    pub(crate) status: Status,
}

const fn stmt(statement: &'static str, sample: Option<&'static str>, status: Status) -> Row {
    Row { statement, kind: None, decl: "", sample, status }
}

const fn kind(statement: &'static str, kind: &'static str, status: Status) -> Row {
    Row { statement, kind: Some(kind), decl: "", sample: Some(""), status }
}

const fn file_kind(statement: &'static str, kind: &'static str, status: Status) -> Row {
    Row { statement, kind: Some(kind), decl: "", sample: None, status }
}

const fn param(
    statement: &'static str,
    kind: &'static str,
    decl: &'static str,
    sample: &'static str,
    status: Status,
) -> Row {
    Row { statement, kind: Some(kind), decl, sample: Some(sample), status }
}

const fn file_param(statement: &'static str, kind: &'static str, decl: &'static str, status: Status) -> Row {
    Row { statement, kind: Some(kind), decl, sample: None, status }
}

use Status::{Ignored, NoEffect, Read, Warned};

/// The statements read before `WorldBegin` in a test scene; the rest follow it.
#[cfg(test)]
const OPTIONS: [&str; 10] = [
    "Camera",
    "Film",
    "Sampler",
    "Integrator",
    "PixelFilter",
    "Accelerator",
    "ColorSpace",
    "Option",
    "LookAt",
    "TransformTimes",
];

/// Every statement, kind and parameter the reader handles, in the order a test scene
/// states them (a statement that needs another, such as `NamedMaterial`, after it).
pub(crate) const ROWS: &[Row] = &[
    stmt("LookAt", Some("0 0 5  0 0 0  0 1 0"), Read),
    kind("Camera", "perspective", Read),
    kind("Camera", "orthographic", Read),
    param("Camera", "*", "float fov", "45", Read),
    param("Camera", "*", "float screenwindow", "[-1 1 -1 1]", Read),
    param("Camera", "*", "float lensradius", "0", Read),
    param("Camera", "*", "float focaldistance", "5", Read),
    param("Camera", "*", "float frameaspectratio", "1", NoEffect),
    kind("Film", "rgb", Read),
    kind("Film", "gbuffer", Warned),
    param("Film", "*", "integer xresolution", "32", Read),
    param("Film", "*", "integer yresolution", "24", Read),
    param("Film", "*", "string filename", "\"out.exr\"", Read),
    param("Film", "*", "float cropwindow", "[0 1 0 1]", Warned),
    param("Film", "*", "integer pixelbounds", "[0 32 0 24]", Warned),
    param("Film", "*", "float iso", "100", Warned),
    param("Film", "*", "float whitebalance", "0", Warned),
    param("Film", "*", "string sensor", "\"cie1931\"", Warned),
    param("Film", "*", "float maxcomponentvalue", "10", Warned),
    param("Film", "*", "bool savefp16", "true", Warned),
    param("Film", "*", "float diagonal", "35", Warned),
    kind("Sampler", "stratified", Read),
    kind("Sampler", "halton", Warned),
    param("Sampler", "*", "integer pixelsamples", "4", Read),
    param("Sampler", "*", "integer seed", "3", NoEffect),
    kind("Integrator", "whitted", Read),
    kind("Integrator", "volpath", Warned),
    param("Integrator", "*", "integer maxdepth", "5", Read),
    kind("PixelFilter", "box", Read),
    kind("PixelFilter", "gaussian", Read),
    kind("PixelFilter", "mitchell", Warned),
    param("PixelFilter", "*", "float xradius", "1", Read),
    param("PixelFilter", "*", "float yradius", "1", NoEffect),
    param("PixelFilter", "gaussian", "float sigma", "0.5", Read),
    stmt("Accelerator", Some("\"bvh\""), Ignored),
    stmt("ColorSpace", Some("\"srgb\""), Ignored),
    stmt("Option", Some("\"bool disablepixeljitter\" true"), Ignored),
    stmt("TransformTimes", Some("0 1"), Ignored),
    stmt("WorldBegin", Some(""), Read),
    stmt("Identity", Some(""), Read),
    stmt("Translate", Some("0 0 0"), Read),
    stmt("Scale", Some("1 1 1"), Read),
    stmt("Rotate", Some("0 0 0 1"), Read),
    stmt("Transform", Some("[1 0 0 0 0 1 0 0 0 0 1 0 0 0 0 1]"), Read),
    stmt("ConcatTransform", Some("[1 0 0 0 0 1 0 0 0 0 1 0 0 0 0 1]"), Read),
    stmt("CoordinateSystem", Some("\"here\""), Read),
    stmt("CoordSysTransform", Some("\"here\""), Read),
    stmt("ActiveTransform", Some("All"), Ignored),
    stmt("AttributeBegin", Some(""), Read),
    stmt("ReverseOrientation", Some(""), Read),
    stmt("Attribute", Some("\"shape\" \"float radius\" 1"), Ignored),
    stmt("MakeNamedMedium", Some("\"fog\" \"string type\" \"homogeneous\""), Ignored),
    stmt("MediumInterface", Some("\"\" \"fog\""), Ignored),
    stmt("AttributeEnd", Some(""), Read),
    stmt("TransformBegin", Some(""), Read),
    stmt("TransformEnd", Some(""), Read),
    stmt("Include", None, Read),
    stmt("Import", None, Read),
    kind("Texture", "checkerboard", Read),
    param("Texture", "checkerboard", "float uscale", "2", Read),
    param("Texture", "checkerboard", "float vscale", "2", Read),
    param("Texture", "checkerboard", "integer dimension", "2", Read),
    param("Texture", "checkerboard", "string mapping", "\"uv\"", NoEffect),
    param("Texture", "checkerboard", "rgb tex1", "[1 1 1]", Read),
    param("Texture", "checkerboard", "rgb tex2", "[0 0 0]", Read),
    file_kind("Texture", "imagemap", Read),
    file_param("Texture", "imagemap", "string filename", Read),
    file_param("Texture", "imagemap", "float scale", Read),
    file_param("Texture", "imagemap", "float uscale", Read),
    file_param("Texture", "imagemap", "float vscale", Read),
    file_param("Texture", "imagemap", "string wrap", NoEffect),
    file_param("Texture", "imagemap", "string filter", NoEffect),
    file_param("Texture", "imagemap", "string encoding", NoEffect),
    file_param("Texture", "imagemap", "bool invert", NoEffect),
    kind("Texture", "constant", Read),
    param("Texture", "constant", "rgb value", "[0.5 0.5 0.5]", Read),
    kind("Texture", "scale", Read),
    param("Texture", "scale", "rgb tex", "[1 1 1]", Read),
    param("Texture", "scale", "float scale", "0.5", Read),
    kind("Texture", "marble", Warned),
    stmt("Texture (float)", None, Read),
    kind("Material", "", Read),
    kind("Material", "interface", Read),
    param("Material", "*", "float displacement", "0", Read),
    file_param("Material", "*", "string normalmap", Read),
    kind("Material", "diffuse", Read),
    param("Material", "diffuse", "rgb reflectance", "[0.5 0.5 0.5]", Read),
    kind("Material", "conductor", Read),
    param("Material", "conductor", "rgb eta", "[0.2 0.9 1.1]", Read),
    param("Material", "conductor", "rgb k", "[3.9 2.4 2.2]", Read),
    file_param("Material", "conductor", "rgb reflectance", Read),
    param("Material", "conductor", "float roughness", "0.1", Read),
    file_param("Material", "conductor", "float uroughness", Read),
    file_param("Material", "conductor", "float vroughness", Read),
    param("Material", "conductor", "bool remaproughness", "true", Read),
    kind("Material", "dielectric", Read),
    kind("Material", "thindielectric", Warned),
    param("Material", "dielectric", "float eta", "1.5", Read),
    param("Material", "dielectric", "float roughness", "0", Read),
    file_param("Material", "dielectric", "float uroughness", Read),
    file_param("Material", "dielectric", "float vroughness", Read),
    param("Material", "dielectric", "bool remaproughness", "true", Read),
    param("Material", "thindielectric", "float eta", "1.5", Read),
    param("Material", "thindielectric", "float roughness", "0", Read),
    file_param("Material", "thindielectric", "float uroughness", Read),
    file_param("Material", "thindielectric", "float vroughness", Read),
    param("Material", "thindielectric", "bool remaproughness", "true", Read),
    kind("Material", "coateddiffuse", Read),
    param("Material", "coateddiffuse", "rgb reflectance", "[0.5 0.5 0.5]", Read),
    param("Material", "coateddiffuse", "float interface.eta", "1.5", Read),
    param("Material", "coateddiffuse", "float thickness", "0.01", NoEffect),
    param("Material", "coateddiffuse", "float roughness", "0", Read),
    file_param("Material", "coateddiffuse", "float uroughness", Read),
    file_param("Material", "coateddiffuse", "float vroughness", Read),
    param("Material", "coateddiffuse", "bool remaproughness", "true", Read),
    kind("Material", "coatedconductor", Read),
    param("Material", "coatedconductor", "float interface.eta", "1.5", Read),
    param("Material", "coatedconductor", "spectrum conductor.eta", "\"metal-Au-eta\"", Read),
    param("Material", "coatedconductor", "spectrum conductor.k", "\"metal-Au-k\"", Read),
    file_param("Material", "coatedconductor", "rgb conductor.reflectance", Read),
    param("Material", "coatedconductor", "float conductor.roughness", "0.1", Read),
    file_param("Material", "coatedconductor", "float conductor.uroughness", Read),
    file_param("Material", "coatedconductor", "float conductor.vroughness", Read),
    param("Material", "coatedconductor", "float interface.roughness", "0", NoEffect),
    file_param("Material", "coatedconductor", "float interface.uroughness", NoEffect),
    file_param("Material", "coatedconductor", "float interface.vroughness", NoEffect),
    param("Material", "coatedconductor", "bool remaproughness", "true", Read),
    param("Material", "coatedconductor", "float thickness", "0.01", NoEffect),
    param("Material", "coatedconductor", "float g", "0", NoEffect),
    param("Material", "coatedconductor", "integer maxdepth", "10", NoEffect),
    param("Material", "coatedconductor", "integer nsamples", "1", NoEffect),
    param("Material", "coatedconductor", "rgb albedo", "[0 0 0]", NoEffect),
    file_kind("Material", "mix", Read),
    file_param("Material", "mix", "string materials", Read),
    file_param("Material", "mix", "float amount", Read),
    kind("Material", "measured", Warned),
    kind("MakeNamedMaterial", "named", Read),
    param("MakeNamedMaterial", "named", "string type", "\"diffuse\"", Read),
    param("MakeNamedMaterial", "named", "rgb reflectance", "[0.5 0.5 0.5]", Read),
    stmt("NamedMaterial", Some("\"named\""), Read),
    kind("LightSource", "point", Read),
    param("LightSource", "point", "point3 from", "[0 0 3]", Read),
    param("LightSource", "point", "rgb I", "[1 1 1]", Read),
    kind("LightSource", "spot", Read),
    param("LightSource", "spot", "point3 from", "[0 0 3]", Read),
    param("LightSource", "spot", "point3 to", "[0 0 0]", Read),
    param("LightSource", "spot", "float coneangle", "30", Read),
    param("LightSource", "spot", "float conedelta", "5", Read),
    param("LightSource", "spot", "rgb I", "[1 1 1]", Read),
    kind("LightSource", "distant", Read),
    param("LightSource", "distant", "point3 from", "[0 0 1]", Read),
    param("LightSource", "distant", "point3 to", "[0 0 0]", Read),
    param("LightSource", "distant", "rgb L", "[1 1 1]", Read),
    kind("LightSource", "infinite", Read),
    param("LightSource", "infinite", "rgb L", "[0.1 0.1 0.1]", Read),
    file_param("LightSource", "infinite", "string filename", Read),
    param("LightSource", "infinite", "float illuminance", "2", Read),
    param("LightSource", "infinite", "point3 portal", "[0 0 0 1 0 0 1 1 0 0 1 0]", Warned),
    kind("LightSource", "goniometric", Ignored),
    param("LightSource", "*", "float scale", "1", Read),
    param("LightSource", "*", "float power", "0", NoEffect),
    kind("Shape", "trianglemesh", Read),
    param("Shape", "trianglemesh", "point3 P", "[0 0 0 1 0 0 0 1 0]", Read),
    param("Shape", "trianglemesh", "integer indices", "[0 1 2]", Read),
    param("Shape", "trianglemesh", "normal N", "[0 0 1 0 0 1 0 0 1]", Read),
    param("Shape", "trianglemesh", "point2 uv", "[0 0 1 0 0 1]", Read),
    file_param("Shape", "trianglemesh", "point2 st", Read),
    param("Shape", "trianglemesh", "vector3 S", "[1 0 0 1 0 0 1 0 0]", NoEffect),
    param("Shape", "trianglemesh", "integer faceIndices", "[0]", NoEffect),
    kind("Shape", "bilinearmesh", Read),
    param("Shape", "bilinearmesh", "point3 P", "[0 0 0 1 0 0 0 1 0 1 1 0]", Read),
    param("Shape", "bilinearmesh", "integer indices", "[0 1 2 3]", Read),
    param("Shape", "bilinearmesh", "normal N", "[0 0 1 0 0 1 0 0 1 0 0 1]", Read),
    param("Shape", "bilinearmesh", "point2 uv", "[0 0 1 0 0 1 1 1]", Read),
    file_param("Shape", "bilinearmesh", "point2 st", Read),
    param("Shape", "bilinearmesh", "vector3 S", "[1 0 0 1 0 0 1 0 0 1 0 0]", NoEffect),
    param("Shape", "bilinearmesh", "integer faceIndices", "[0]", NoEffect),
    kind("Shape", "loopsubdiv", Read),
    param("Shape", "loopsubdiv", "point3 P", "[1 1 1 -1 -1 1 -1 1 -1 1 -1 -1]", Read),
    param("Shape", "loopsubdiv", "integer indices", "[0 1 2 0 3 1 0 2 3 1 3 2]", Read),
    param("Shape", "loopsubdiv", "integer levels", "1", Read),
    file_kind("Shape", "plymesh", Read),
    file_param("Shape", "plymesh", "string filename", Read),
    file_param("Shape", "plymesh", "string displacement", Warned),
    file_param("Shape", "plymesh", "float edgelength", NoEffect),
    kind("Shape", "sphere", Read),
    param("Shape", "sphere", "float radius", "0.5", Read),
    param("Shape", "sphere", "float zmin", "-0.5", Warned),
    param("Shape", "sphere", "float zmax", "0.5", Warned),
    param("Shape", "sphere", "float phimax", "360", Warned),
    kind("Shape", "disk", Read),
    param("Shape", "disk", "float radius", "1", Read),
    param("Shape", "disk", "float height", "0", Read),
    param("Shape", "disk", "float innerradius", "0.2", Read),
    param("Shape", "disk", "float phimax", "360", NoEffect),
    kind("Shape", "cylinder", Ignored),
    stmt("ObjectBegin", Some("\"thing\""), Read),
    stmt("ObjectEnd", Some(""), Read),
    stmt("ObjectInstance", Some("\"thing\""), Read),
    kind("AreaLightSource", "diffuse", Read),
    param("AreaLightSource", "diffuse", "rgb L", "[1 1 1]", Read),
    param("AreaLightSource", "diffuse", "float scale", "1", Read),
    param("AreaLightSource", "diffuse", "bool twosided", "false", Read),
    param("AreaLightSource", "diffuse", "float power", "1", Warned),
    param("AreaLightSource", "diffuse", "string filename", "\"e.png\"", Warned),
    stmt("WorldEnd", Some(""), Read),
];

/// Whether the table lists parameter `name` for `kind` of `statement` (under the kind,
/// or `*`, every kind of it).
fn listed(statement: &str, kind: &str, name: &str) -> bool {
    ROWS.iter().any(|r| {
        r.statement == statement
            && (r.kind == Some(kind) || r.kind == Some("*"))
            && r.decl.rsplit(' ').next() == Some(name)
            && !r.decl.is_empty()
    })
}

/// The parameters of a statement that its reader asked for and the table does not list,
/// as "Statement \"kind\" name". A `MakeNamedMaterial` is listed as the `Material` of
/// its `type` (its own kind being the name it makes).
pub(super) fn unlisted(statement: &str, kind: &str, p: &Params) -> Vec<String> {
    let names = p.queried();
    let material_type = if statement == "MakeNamedMaterial" {
        p.string("type").unwrap_or("diffuse").to_owned()
    } else {
        String::new()
    };
    names
        .into_iter()
        .filter(|name| {
            !(listed(statement, kind, name)
                || statement == "MakeNamedMaterial"
                    && (listed("Material", &material_type, name) || listed(statement, "named", name)))
        })
        .map(|name| format!("{statement} \"{kind}\" {name}"))
        .collect()
}

/// The table as `docs/pbrt.md` holds it (statement, parameter, status), one row each.
#[must_use]
pub fn markdown() -> String {
    let mut out = String::from("| statement | parameter | status |\n|---|---|---|\n");
    for r in ROWS {
        let statement = match r.kind {
            None => format!("`{}`", r.statement),
            Some("*") => format!("`{}` (every kind)", r.statement),
            Some(kind) => format!("`{} \"{kind}\"`", r.statement),
        };
        let parameter = if r.decl.is_empty() { "—".to_owned() } else { format!("`\"{}\"`", r.decl) };
        out += &format!("| {statement} | {parameter} | {} |\n", r.status.text());
    }
    out
}

/// A scene that states every row that needs no file: each statement and kind once, with
/// every parameter the table lists for it.
#[cfg(test)]
fn every_row_scene() -> String {
    let mut options = String::new();
    let mut world = String::new();
    let mut done: Vec<(&str, &str)> = Vec::new();
    for r in ROWS {
        let out = if OPTIONS.contains(&r.statement) { &mut options } else { &mut world };
        match (r.kind, r.sample) {
            (_, None) | (Some("*"), _) => {}
            (None, Some(args)) => *out += &format!("{} {args}\n", r.statement),
            (Some(kind), Some(_)) => {
                if done.contains(&(r.statement, kind)) {
                    continue;
                }
                done.push((r.statement, kind));
                let params: String = ROWS
                    .iter()
                    .filter(|q| q.statement == r.statement && (q.kind == Some(kind) || q.kind == Some("*")))
                    .filter(|q| !q.decl.is_empty())
                    .filter_map(|q| q.sample.map(|v| format!(" \"{}\" {v}", q.decl)))
                    .collect();
                *out += &match r.statement {
                    "Texture" => format!("Texture \"t-{kind}\" \"spectrum\" \"{kind}\"{params}\n"),
                    "MakeNamedMaterial" => format!("MakeNamedMaterial \"{kind}\"{params}\n"),
                    s => format!("{s} \"{kind}\"{params}\n"),
                };
            }
        }
    }
    format!("{options}{world}")
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::path::Path;

    #[test]
    fn a_scene_of_every_row_reads_without_unlisted_or_unused_parameters() {
        let text = every_row_scene();
        let mut r = super::super::Reader::new();
        r.text(Path::new("every-row.pbrt"), &text).unwrap_or_else(|e| panic!("{e}\n{text}"));
        assert!(
            r.unlisted.is_empty(),
            "the reader reads parameters the table does not list: {:?}",
            r.unlisted
        );
        let unused: Vec<&String> = r
            .warnings
            .0
            .iter()
            .filter(|w| w.contains(": parameter \"") && w.contains("is not used"))
            .collect();
        assert!(unused.is_empty(), "parameters the table lists are not used: {unused:?}\n{text}");
        // Every statement the table names is one the reader knows (an unknown one is an
        // error above), and every kind row was stated.
        assert!(
            text.contains("Shape \"loopsubdiv\"") && text.contains("Texture \"t-checkerboard\""),
            "{text}"
        );
    }

    #[test]
    fn a_parameter_asked_for_and_not_listed_is_reported() {
        let path = Path::new("t.pbrt");
        let text = "Material \"diffuse\" \"float roughness\" 0.3 \"rgb reflectance\" [1 0 0]";
        let mut c = super::super::params::Cursor::new(path, text.to_owned()).unwrap();
        assert_eq!(c.statement().unwrap().as_deref(), Some("Material"));
        assert_eq!(c.string().unwrap(), "diffuse");
        let p = c.params().unwrap();
        let _ = (p.colour_value("reflectance"), p.float("roughness", 0.0), p.float("sheen", 0.0));
        // The table lists a diffuse material's reflectance, not its roughness (which the
        // reader does not read) nor a parameter it has never heard of.
        assert_eq!(
            unlisted("Material", "diffuse", &p),
            ["Material \"diffuse\" roughness", "Material \"diffuse\" sheen"]
        );
        assert!(listed("LightSource", "spot", "scale"), "`*` rows hold for every kind");
        assert!(listed("Material", "conductor", "roughness"));
    }

    #[test]
    fn the_coverage_table_in_docs_pbrt_md_is_current() {
        let doc = std::fs::read_to_string(Path::new(env!("CARGO_MANIFEST_DIR")).join("../../docs/pbrt.md"))
            .unwrap();
        let (begin, end) = ("<!-- coverage: begin -->\n", "<!-- coverage: end -->");
        let start = doc.find(begin).expect("docs/pbrt.md has the coverage markers") + begin.len();
        let stop = doc[start..].find(end).expect("docs/pbrt.md has the end marker") + start;
        assert!(
            doc[start..stop] == markdown(),
            "docs/pbrt.md's coverage table is out of date: run `cargo run -p whitted-formats --example pbrt-coverage`"
        );
    }
}
