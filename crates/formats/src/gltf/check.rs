//! Checks every cross-reference of a glTF document before the `gltf` crate sees it: the
//! crate's validation indexes arrays with the document's numbers and panics on one out of
//! range (found by the malformed-input tests). Here each reference is checked against the
//! length of the array it points into, and the message names it.

use serde_json::Value;

/// The JSON of a `.gltf` file, or the JSON chunk of a `.glb` (binary glTF, spec §4.4).
///
/// # Errors
/// A GLB header or chunk that does not fit the file, or JSON that does not parse.
pub fn document_json(bytes: &[u8]) -> Result<Value, String> {
    let json = if bytes.starts_with(b"glTF") {
        let word =
            |at: usize| bytes.get(at..at + 4).map(|b| u32::from_le_bytes([b[0], b[1], b[2], b[3]]) as usize);
        let total = word(8).ok_or("the GLB header is truncated")?;
        if total > bytes.len() {
            return Err(format!("the GLB header says {total} bytes, the file holds {}", bytes.len()));
        }
        let len = word(12).ok_or("the GLB has no JSON chunk")?;
        if word(16) != Some(0x4E4F_534A) {
            return Err("the first GLB chunk is not JSON".into());
        }
        bytes.get(20..20 + len).ok_or("the GLB's JSON chunk is longer than the file")?
    } else {
        bytes
    };
    serde_json::from_slice(json).map_err(|e| e.to_string())
}

/// An array that an index refers into: a pointer from the document's root, or (for an
/// animation's samplers) from the item that holds the array of items being checked.
#[derive(Clone, Copy)]
enum Target {
    /// `(pointer from the root, name in messages)`.
    Doc(&'static str, &'static str),
    /// `(pointer from the enclosing item, name in messages)`.
    Parent(&'static str, &'static str),
}

/// How an item holds references, each named in messages as the item's path then `label`.
#[derive(Clone, Copy)]
enum Refs {
    /// One optional index at a pointer.
    One(&'static str),
    /// One index at a pointer that must be there (a missing one reads as `null`).
    Required(&'static str),
    /// Every element of the array at a pointer (`label[k]`).
    Each(&'static str),
    /// Every value of the object at a pointer (`label.name`).
    Values(&'static str),
    /// Every value of every object in the array at a pointer (`label[k].name`).
    EachValues(&'static str),
}

/// A table row: the references of one kind that an item holds, and their target.
type Reference = (Refs, &'static str, Target);

/// The items of an array (`key` within the document, or within each item of the enclosing
/// array), the references each holds, and the arrays nested in each item.
struct Items {
    key: &'static str,
    refs: &'static [Reference],
    inner: &'static [Items],
}

const NODES: Target = Target::Doc("/nodes", "nodes");
const ACCESSORS: Target = Target::Doc("/accessors", "accessors");
const BUFFER_VIEWS: Target = Target::Doc("/bufferViews", "buffer views");
const TEXTURES: Target = Target::Doc("/textures", "textures");

/// Every reference of a glTF 2.0 document (spec §5), in the order they are checked.
const REFERENCES: &[Items] = &[
    Items { key: "scenes", refs: &[(Refs::Each("/nodes"), ".nodes", NODES)], inner: &[] },
    Items {
        key: "nodes",
        refs: &[
            (Refs::Each("/children"), ".children", NODES),
            (Refs::One("/mesh"), ".mesh", Target::Doc("/meshes", "meshes")),
            (Refs::One("/camera"), ".camera", Target::Doc("/cameras", "cameras")),
            (Refs::One("/skin"), ".skin", Target::Doc("/skins", "skins")),
            (
                Refs::One("/extensions/KHR_lights_punctual/light"),
                " light",
                Target::Doc("/extensions/KHR_lights_punctual/lights", "lights"),
            ),
        ],
        inner: &[],
    },
    Items {
        key: "meshes",
        refs: &[],
        inner: &[Items {
            key: "primitives",
            refs: &[
                (Refs::Values("/attributes"), ".attributes", ACCESSORS),
                (Refs::One("/indices"), ".indices", ACCESSORS),
                (Refs::One("/material"), ".material", Target::Doc("/materials", "materials")),
                (Refs::EachValues("/targets"), ".targets", ACCESSORS),
            ],
            inner: &[],
        }],
    },
    Items {
        key: "accessors",
        refs: &[
            (Refs::One("/bufferView"), ".bufferView", BUFFER_VIEWS),
            (Refs::One("/sparse/indices/bufferView"), ".sparse.indices.bufferView", BUFFER_VIEWS),
            (Refs::One("/sparse/values/bufferView"), ".sparse.values.bufferView", BUFFER_VIEWS),
        ],
        inner: &[],
    },
    Items {
        key: "bufferViews",
        refs: &[(Refs::Required("/buffer"), ".buffer", Target::Doc("/buffers", "buffers"))],
        inner: &[],
    },
    Items {
        key: "materials",
        refs: &[
            (
                Refs::One("/pbrMetallicRoughness/baseColorTexture/index"),
                ".pbrMetallicRoughness.baseColorTexture index",
                TEXTURES,
            ),
            (
                Refs::One("/pbrMetallicRoughness/metallicRoughnessTexture/index"),
                ".pbrMetallicRoughness.metallicRoughnessTexture index",
                TEXTURES,
            ),
            (Refs::One("/normalTexture/index"), ".normalTexture index", TEXTURES),
            (Refs::One("/occlusionTexture/index"), ".occlusionTexture index", TEXTURES),
            (Refs::One("/emissiveTexture/index"), ".emissiveTexture index", TEXTURES),
            (
                Refs::One("/extensions/KHR_materials_transmission/transmissionTexture/index"),
                ".extensions.KHR_materials_transmission.transmissionTexture index",
                TEXTURES,
            ),
        ],
        inner: &[],
    },
    Items {
        key: "textures",
        refs: &[
            (Refs::One("/source"), ".source", Target::Doc("/images", "images")),
            (Refs::One("/sampler"), ".sampler", Target::Doc("/samplers", "samplers")),
        ],
        inner: &[],
    },
    Items { key: "images", refs: &[(Refs::One("/bufferView"), ".bufferView", BUFFER_VIEWS)], inner: &[] },
    Items {
        key: "skins",
        refs: &[
            (Refs::Each("/joints"), ".joints", NODES),
            (Refs::One("/skeleton"), ".skeleton", NODES),
            (Refs::One("/inverseBindMatrices"), ".inverseBindMatrices", ACCESSORS),
        ],
        inner: &[],
    },
    Items {
        key: "animations",
        refs: &[],
        inner: &[
            Items {
                key: "channels",
                refs: &[
                    (Refs::Required("/sampler"), ".sampler", Target::Parent("/samplers", "samplers")),
                    (Refs::One("/target/node"), ".target.node", NODES),
                ],
                inner: &[],
            },
            Items {
                key: "samplers",
                refs: &[
                    (Refs::Required("/input"), ".input", ACCESSORS),
                    (Refs::Required("/output"), ".output", ACCESSORS),
                ],
                inner: &[],
            },
        ],
    },
];

/// Index `v` (at `what`, when given) lies within the `n` elements of `target`.
fn check_index(what: &str, v: Option<&Value>, target: &str, n: usize) -> Result<(), String> {
    match v {
        None => Ok(()),
        Some(v) => match v.as_u64() {
            Some(i) if (i as usize) < n => Ok(()),
            _ => Err(format!("{what} = {v}, but there are {n} {target}")),
        },
    }
}

/// The array at `pointer` in `v`, empty when there is none.
fn array<'v>(v: &'v Value, pointer: &str) -> &'v [Value] {
    v.pointer(pointer).and_then(Value::as_array).map_or(&[], Vec::as_slice)
}

/// Checks the items `items` of `parent` (the document, or an enclosing item), whose path in
/// messages begins with `prefix`.
fn check_items(doc: &Value, parent: &Value, prefix: &str, items: &Items) -> Result<(), String> {
    for (i, item) in array(parent, &format!("/{}", items.key)).iter().enumerate() {
        let at = format!("{prefix}{}[{i}]", items.key);
        for &(refs, label, target) in items.refs {
            let (n, name) = match target {
                Target::Doc(pointer, name) => (array(doc, pointer).len(), name),
                Target::Parent(pointer, name) => (array(parent, pointer).len(), name),
            };
            match refs {
                Refs::One(pointer) => check_index(&format!("{at}{label}"), item.pointer(pointer), name, n)?,
                Refs::Required(pointer) => check_index(
                    &format!("{at}{label}"),
                    item.pointer(pointer).or(Some(&Value::Null)),
                    name,
                    n,
                )?,
                Refs::Each(pointer) => {
                    for (k, v) in array(item, pointer).iter().enumerate() {
                        check_index(&format!("{at}{label}[{k}]"), Some(v), name, n)?;
                    }
                }
                Refs::Values(pointer) => {
                    for (key, v) in item.pointer(pointer).and_then(Value::as_object).into_iter().flatten() {
                        check_index(&format!("{at}{label}.{key}"), Some(v), name, n)?;
                    }
                }
                Refs::EachValues(pointer) => {
                    for (k, object) in array(item, pointer).iter().enumerate() {
                        for (key, v) in object.as_object().into_iter().flatten() {
                            check_index(&format!("{at}{label}[{k}].{key}"), Some(v), name, n)?;
                        }
                    }
                }
            }
        }
        for inner in items.inner {
            check_items(doc, item, &format!("{at}."), inner)?;
        }
    }
    Ok(())
}

/// Every index in `doc` that refers into one of its arrays lies within that array.
///
/// # Errors
/// The first reference out of range, as `meshes[0].primitives[0].attributes.POSITION = 7,
/// but there are 2 accessors`.
pub fn check_references(doc: &Value) -> Result<(), String> {
    let scenes = doc.get("scenes").and_then(Value::as_array).map_or(0, Vec::len);
    check_index("scene", doc.get("scene"), "scenes", scenes)?;
    for items in REFERENCES {
        check_items(doc, doc, "", items)?;
    }
    for (i, l) in doc
        .pointer("/extensions/KHR_lights_punctual/lights")
        .and_then(Value::as_array)
        .into_iter()
        .flatten()
        .enumerate()
    {
        let ty = l.get("type").and_then(Value::as_str);
        match ty {
            Some("point" | "directional") => {}
            Some("spot") if l.get("spot").is_some_and(Value::is_object) => {}
            Some("spot") => return Err(format!("lights[{i}] is a spot light without \"spot\"")),
            _ => return Err(format!("lights[{i}].type must be \"point\", \"directional\" or \"spot\"")),
        }
    }
    Ok(())
}

/// What the `gltf` crate assumes of a document whose references are in range
/// ([`check_references`] first): the accessor types a primitive uses, the byte ranges of
/// accessors and buffer views, and each image's source.
///
/// # Errors
/// The first violation, e.g. `meshes[0].primitives[0].indices (accessor 1) must be
/// unsigned integer SCALAR`.
pub fn check_layout(doc: &Value) -> Result<(), String> {
    let each = |key: &str| doc.get(key).and_then(Value::as_array).cloned().unwrap_or_default();
    let list = |v: &Value, key: &str| v.get(key).and_then(Value::as_array).cloned().unwrap_or_default();
    // What the `gltf` crate's readers assume of the accessors a primitive uses (it reaches
    // `unreachable!` otherwise): indices are unsigned integer scalars, positions and normals
    // float 3-vectors, texture coordinates 2-vectors of float or normalised u8/u16; and
    // every accessor's bytes lie inside its buffer view and every view inside its buffer.
    let accessors = each("accessors");
    let kind = |a: usize| {
        let acc = accessors.get(a)?;
        Some((acc.get("componentType")?.as_u64()?, acc.get("type")?.as_str()?.to_owned()))
    };
    for (i, mesh) in each("meshes").iter().enumerate() {
        for (p, prim) in list(mesh, "primitives").iter().enumerate() {
            let at = format!("meshes[{i}].primitives[{p}]");
            let expect = |what: &str,
                          a: Option<&Value>,
                          ok: &dyn Fn(u64, &str) -> bool,
                          needs: &str|
             -> Result<(), String> {
                let Some(a) = a.and_then(Value::as_u64) else { return Ok(()) };
                match kind(a as usize) {
                    Some((ct, ty)) if ok(ct, &ty) => Ok(()),
                    _ => Err(format!("{at}.{what} (accessor {a}) must be {needs}")),
                }
            };
            expect(
                "indices",
                prim.get("indices"),
                &|ct, ty| matches!(ct, 5121 | 5123 | 5125) && ty == "SCALAR",
                "unsigned integer SCALAR",
            )?;
            let attrs = prim.get("attributes");
            expect(
                "attributes.POSITION",
                attrs.and_then(|a| a.get("POSITION")),
                &|ct, ty| ct == 5126 && ty == "VEC3",
                "float VEC3",
            )?;
            expect(
                "attributes.NORMAL",
                attrs.and_then(|a| a.get("NORMAL")),
                &|ct, ty| ct == 5126 && ty == "VEC3",
                "float VEC3",
            )?;
            expect(
                "attributes.TANGENT",
                attrs.and_then(|a| a.get("TANGENT")),
                &|ct, ty| ct == 5126 && ty == "VEC4",
                "float VEC4",
            )?;
            for (name, a) in attrs.and_then(Value::as_object).into_iter().flatten() {
                if name.starts_with("COLOR_") {
                    expect(
                        &format!("attributes.{name}"),
                        Some(a),
                        &|ct, ty| matches!(ct, 5126 | 5121 | 5123) && matches!(ty, "VEC3" | "VEC4"),
                        "VEC3 or VEC4 of float, u8 or u16",
                    )?;
                }
                if name.starts_with("TEXCOORD_") {
                    expect(
                        &format!("attributes.{name}"),
                        Some(a),
                        &|ct, ty| matches!(ct, 5126 | 5121 | 5123) && ty == "VEC2",
                        "VEC2 of float, u8 or u16",
                    )?;
                }
            }
        }
    }
    let views = each("bufferViews");
    let buffers = each("buffers");
    let num = |v: &Value, key: &str| v.get(key).and_then(Value::as_u64).unwrap_or(0);
    for (i, v) in views.iter().enumerate() {
        let buffer = buffers.get(num(v, "buffer") as usize).map_or(0, |b| num(b, "byteLength"));
        let end = num(v, "byteOffset").checked_add(num(v, "byteLength"));
        if end.is_none_or(|e| e > buffer) {
            return Err(format!("bufferViews[{i}] reaches past the end of its buffer ({buffer} bytes)"));
        }
    }
    for (i, a) in accessors.iter().enumerate() {
        let Some(view) = a.get("bufferView").and_then(Value::as_u64).and_then(|v| views.get(v as usize))
        else {
            continue;
        };
        let components = match a.get("type").and_then(Value::as_str) {
            Some("SCALAR") => 1,
            Some("VEC2") => 2,
            Some("VEC3") => 3,
            Some("VEC4" | "MAT2") => 4,
            Some("MAT3") => 9,
            Some("MAT4") => 16,
            _ => return Err(format!("accessors[{i}].type is not a glTF accessor type")),
        };
        let size = match num(a, "componentType") {
            5120 | 5121 => 1,
            5122 | 5123 => 2,
            5125 | 5126 => 4,
            _ => return Err(format!("accessors[{i}].componentType is not a glTF component type")),
        };
        let element = components * size;
        let stride = view.get("byteStride").and_then(Value::as_u64).unwrap_or(element).max(element);
        let count = num(a, "count");
        let needed = if count == 0 {
            Some(0)
        } else {
            (count - 1)
                .checked_mul(stride)
                .and_then(|b| b.checked_add(element))
                .and_then(|b| b.checked_add(num(a, "byteOffset")))
        };
        if needed.is_none_or(|n| n > num(view, "byteLength")) {
            return Err(format!("accessors[{i}] ({count} elements) reaches past the end of its buffer view"));
        }
    }
    for (i, img) in each("images").iter().enumerate() {
        // glTF 2.0 §5.17: an image has a `uri` or a `bufferView`, and a `bufferView` needs
        // a `mimeType` (the gltf crate unwraps both; found by fuzzing).
        match (img.get("uri"), img.get("bufferView")) {
            (None, None) => return Err(format!("images[{i}] has neither a uri nor a bufferView")),
            (Some(_), Some(_)) => return Err(format!("images[{i}] has both a uri and a bufferView")),
            (None, Some(_)) if img.get("mimeType").is_none() => {
                return Err(format!("images[{i}] has a bufferView but no mimeType"));
            }
            _ => {}
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn references_out_of_range_are_named() {
        let doc: Value = serde_json::from_str(r#"{"asset":{"version":"2.0"},"meshes":[{"primitives":[{"attributes":{"POSITION":3}}]}],"accessors":[{}]}"#).unwrap();
        assert_eq!(
            check_references(&doc).unwrap_err(),
            "meshes[0].primitives[0].attributes.POSITION = 3, but there are 1 accessors"
        );
        let doc: Value = serde_json::from_str(r#"{"nodes":[{"children":[0, -1]}]}"#).unwrap();
        assert!(check_references(&doc).unwrap_err().starts_with("nodes[0].children[1] = -1"));
        let doc: Value =
            serde_json::from_str(r#"{"extensions":{"KHR_lights_punctual":{"lights":[{"type":"spot"}]}}}"#)
                .unwrap();
        assert!(check_references(&doc).is_err());
        assert!(document_json(b"glTF\x02\0\0\0\xff\xff\0\0").is_err());
        // Float indices (found by fuzzing: the gltf crate reaches `unreachable!`).
        let doc: Value = serde_json::from_str(
            r#"{"meshes":[{"primitives":[{"attributes":{"POSITION":0},"indices":0}]}],"accessors":[{"bufferView":0,"componentType":5126,"count":1,"type":"VEC3"}],"bufferViews":[{"buffer":0,"byteLength":12}],"buffers":[{"byteLength":12}]}"#,
        )
        .unwrap();
        assert_eq!(
            check_layout(&doc).unwrap_err(),
            "meshes[0].primitives[0].indices (accessor 0) must be unsigned integer SCALAR"
        );
        let doc: Value = serde_json::from_str(r#"{"accessors":[{"bufferView":0,"componentType":5126,"count":2,"type":"VEC3"}],"bufferViews":[{"buffer":0,"byteLength":12}],"buffers":[{"byteLength":12}]}"#).unwrap();
        assert!(check_layout(&doc).unwrap_err().contains("reaches past the end of its buffer view"));
        // An image in a buffer view without its MIME type (found by fuzzing: the crate unwraps it).
        let doc: Value = serde_json::from_str(r#"{"images":[{"bufferView":0}],"bufferViews":[{"buffer":0,"byteLength":4}],"buffers":[{"byteLength":4}]}"#).unwrap();
        assert_eq!(check_layout(&doc).unwrap_err(), "images[0] has a bufferView but no mimeType");
        let doc: Value = serde_json::from_str(r#"{"images":[{}]}"#).unwrap();
        assert_eq!(check_layout(&doc).unwrap_err(), "images[0] has neither a uri nor a bufferView");
    }
}
