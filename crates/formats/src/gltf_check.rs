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

/// Every index in `doc` that refers into one of its arrays lies within that array.
///
/// # Errors
/// The first reference out of range, as `meshes[0].primitives[0].attributes.POSITION = 7,
/// but there are 2 accessors`.
pub fn check_references(doc: &Value) -> Result<(), String> {
    let len = |key: &str| doc.get(key).and_then(Value::as_array).map_or(0, Vec::len);
    let lights =
        doc.pointer("/extensions/KHR_lights_punctual/lights").and_then(Value::as_array).map_or(0, Vec::len);
    let check = |what: &str, v: Option<&Value>, target: &str, n: usize| -> Result<(), String> {
        match v {
            None => Ok(()),
            Some(v) => match v.as_u64() {
                Some(i) if (i as usize) < n => Ok(()),
                _ => Err(format!("{what} = {v}, but there are {n} {target}")),
            },
        }
    };
    let each = |key: &str| doc.get(key).and_then(Value::as_array).cloned().unwrap_or_default();
    let list = |v: &Value, key: &str| v.get(key).and_then(Value::as_array).cloned().unwrap_or_default();
    check("scene", doc.get("scene"), "scenes", len("scenes"))?;
    for (s, scene) in each("scenes").iter().enumerate() {
        for (k, n) in list(scene, "nodes").iter().enumerate() {
            check(&format!("scenes[{s}].nodes[{k}]"), Some(n), "nodes", len("nodes"))?;
        }
    }
    for (i, node) in each("nodes").iter().enumerate() {
        for (k, c) in list(node, "children").iter().enumerate() {
            check(&format!("nodes[{i}].children[{k}]"), Some(c), "nodes", len("nodes"))?;
        }
        check(&format!("nodes[{i}].mesh"), node.get("mesh"), "meshes", len("meshes"))?;
        check(&format!("nodes[{i}].camera"), node.get("camera"), "cameras", len("cameras"))?;
        check(&format!("nodes[{i}].skin"), node.get("skin"), "skins", len("skins"))?;
        check(
            &format!("nodes[{i}] light"),
            node.pointer("/extensions/KHR_lights_punctual/light"),
            "lights",
            lights,
        )?;
    }
    for (i, mesh) in each("meshes").iter().enumerate() {
        for (p, prim) in list(mesh, "primitives").iter().enumerate() {
            let at = format!("meshes[{i}].primitives[{p}]");
            if let Some(attrs) = prim.get("attributes").and_then(Value::as_object) {
                for (name, a) in attrs {
                    check(&format!("{at}.attributes.{name}"), Some(a), "accessors", len("accessors"))?;
                }
            }
            check(&format!("{at}.indices"), prim.get("indices"), "accessors", len("accessors"))?;
            check(&format!("{at}.material"), prim.get("material"), "materials", len("materials"))?;
            for (t, target) in list(prim, "targets").iter().enumerate() {
                for (name, a) in target.as_object().into_iter().flatten() {
                    check(&format!("{at}.targets[{t}].{name}"), Some(a), "accessors", len("accessors"))?;
                }
            }
        }
    }
    for (i, a) in each("accessors").iter().enumerate() {
        check(
            &format!("accessors[{i}].bufferView"),
            a.get("bufferView"),
            "buffer views",
            len("bufferViews"),
        )?;
        check(
            &format!("accessors[{i}].sparse.indices.bufferView"),
            a.pointer("/sparse/indices/bufferView"),
            "buffer views",
            len("bufferViews"),
        )?;
        check(
            &format!("accessors[{i}].sparse.values.bufferView"),
            a.pointer("/sparse/values/bufferView"),
            "buffer views",
            len("bufferViews"),
        )?;
    }
    for (i, v) in each("bufferViews").iter().enumerate() {
        check(
            &format!("bufferViews[{i}].buffer"),
            v.get("buffer").or(Some(&Value::Null)),
            "buffers",
            len("buffers"),
        )?;
    }
    for (i, m) in each("materials").iter().enumerate() {
        for slot in [
            "/pbrMetallicRoughness/baseColorTexture",
            "/pbrMetallicRoughness/metallicRoughnessTexture",
            "/normalTexture",
            "/occlusionTexture",
            "/emissiveTexture",
            "/extensions/KHR_materials_transmission/transmissionTexture",
        ] {
            check(
                &format!("materials[{i}]{} index", slot.replace('/', ".")),
                m.pointer(&format!("{slot}/index")),
                "textures",
                len("textures"),
            )?;
        }
    }
    for (i, t) in each("textures").iter().enumerate() {
        check(&format!("textures[{i}].source"), t.get("source"), "images", len("images"))?;
        check(&format!("textures[{i}].sampler"), t.get("sampler"), "samplers", len("samplers"))?;
    }
    for (i, img) in each("images").iter().enumerate() {
        check(&format!("images[{i}].bufferView"), img.get("bufferView"), "buffer views", len("bufferViews"))?;
    }
    for (i, s) in each("skins").iter().enumerate() {
        for (k, j) in list(s, "joints").iter().enumerate() {
            check(&format!("skins[{i}].joints[{k}]"), Some(j), "nodes", len("nodes"))?;
        }
        check(&format!("skins[{i}].skeleton"), s.get("skeleton"), "nodes", len("nodes"))?;
        check(
            &format!("skins[{i}].inverseBindMatrices"),
            s.get("inverseBindMatrices"),
            "accessors",
            len("accessors"),
        )?;
    }
    for (i, anim) in each("animations").iter().enumerate() {
        let samplers = list(anim, "samplers");
        for (k, c) in list(anim, "channels").iter().enumerate() {
            check(
                &format!("animations[{i}].channels[{k}].sampler"),
                c.get("sampler").or(Some(&Value::Null)),
                "samplers",
                samplers.len(),
            )?;
            check(
                &format!("animations[{i}].channels[{k}].target.node"),
                c.pointer("/target/node"),
                "nodes",
                len("nodes"),
            )?;
        }
        for (k, s) in samplers.iter().enumerate() {
            check(
                &format!("animations[{i}].samplers[{k}].input"),
                s.get("input").or(Some(&Value::Null)),
                "accessors",
                len("accessors"),
            )?;
            check(
                &format!("animations[{i}].samplers[{k}].output"),
                s.get("output").or(Some(&Value::Null)),
                "accessors",
                len("accessors"),
            )?;
        }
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
    }
}
