//! Loading Tungsten scenes: the real ones, the `.wo3` reader, the lenient JSON, and every
//! kind of error (missing file, unknown type, bad value), without a renderer.

mod common;

use quintet::scene::{self, mesh::Mesh, PrimitiveKind, Shape};

#[test]
fn real_scenes_load_completely() {
    for (relative, primitives, triangles) in [
        ("cornell-box/scene.json", 8, 0),
        ("spaceship/scene.json", 89, 257_480),
        ("materialtest/materialtest.json", 5, 80_768),
    ] {
        let Some(path) = common::shared_scene(relative) else { continue };
        let scene = scene::load(&path).unwrap();
        assert_eq!(scene.primitives.len(), primitives, "{relative}");
        let count: usize = scene
            .surfaces()
            .map(|(_, _, s)| match &s.shape {
                Shape::Mesh { mesh, .. } => mesh.triangles.len(),
                _ => 0,
            })
            .sum();
        assert_eq!(count, triangles, "{relative}");
        let summary = quintet::inspect::summary(&scene);
        assert!(summary.contains(&format!("primitives  {primitives} total")), "{summary}");
    }
}

#[test]
fn wo3_reader_reads_materialtests_meshes() {
    for name in ["Ring.wo3", "Stand.wo3", "T-Ball.wo3"] {
        let Some(path) = common::shared_scene(&format!("materialtest/{name}")) else { continue };
        let mesh = Mesh::load(&path).unwrap();
        assert!(!mesh.triangles.is_empty(), "{name}");
        assert_eq!(mesh.normals.as_ref().unwrap().len(), mesh.positions.len());
        assert_eq!(mesh.materials.as_ref().unwrap().len(), mesh.triangles.len());
        let n = mesh.positions.len() as u32;
        assert!(mesh.triangles.iter().flatten().all(|&v| v < n), "{name}: indices in range");
        let unit = mesh
            .normals
            .unwrap()
            .iter()
            .filter(|v| ((v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt() - 1.0).abs() < 1e-3)
            .count();
        assert!(unit as f64 > 0.99 * n as f64, "{name}: normals are unit vectors");
        let file_size = std::fs::metadata(&path).unwrap().len() as usize;
        assert_eq!(
            file_size,
            16 + 32 * mesh.positions.len() + 16 * mesh.triangles.len(),
            "{name}: layout accounts for every byte"
        );
    }
}

#[test]
fn lenient_json_as_tungsten_reads_it() {
    let (_dir, path) = common::write_scene(
        r#"// a scene with everything rapidjson's lenient flags allow
        {
            "bsdfs": [{"name": "a", "type": "lambert", "albedo": 0.5,},],
            /* a block comment */
            "primitives": [
                {"type": "sphere", "bsdf": "a", "transform": {"scale": 2, "position": [0, 0, 0],},},
                {"type": "infinite_sphere", "emission": [1, 1, 1]},
            ],
            "camera": {"fov": 45, "resolution": 64, "transform": {"position": [0, 0, 5], "look_at": [0, 0, 0]}},
            "renderer": {"spp": 8, "timeout": Infinity, "weird": -Inf, "nothing": NaN},
        }"#,
    );
    let scene = scene::load(&path).unwrap();
    assert_eq!(scene.primitives.len(), 2);
    assert_eq!(scene.camera.resolution, (64, 64));
    assert_eq!(scene.render.spp, 8);
    assert!(matches!(scene.primitives[1].kind, PrimitiveKind::Environment(_)));
}

#[test]
fn every_missing_file_is_listed_at_once() {
    let (dir, path) = common::write_scene(
        r#"{"bsdfs": [{"name": "t", "type": "lambert", "albedo": "textures/wood.png"}],
            "primitives": [
                {"type": "mesh", "file": "models/a.obj", "bsdf": "t"},
                {"type": "mesh", "file": "models/b.wo3", "bsdf": "t"}
            ]}"#,
    );
    let err = scene::load(&path).unwrap_err().to_string();
    assert!(err.contains("3 referenced file(s) are missing"), "{err}");
    for missing in ["textures/wood.png", "models/a.obj", "models/b.wo3"] {
        assert!(err.contains(&dir.path().join(missing).display().to_string()), "{missing} in {err}");
    }
    assert!(err.contains("primitives[1].file"), "{err}");
}

#[test]
fn unknown_types_name_file_path_and_value() {
    for (json, path_in_error, value) in [
        (r#"{"primitives": [{"type": "teapot"}]}"#, "primitives[0]", "unknown primitive type `teapot`"),
        (r#"{"bsdfs": [{"name": "x", "type": "velvet"}]}"#, "bsdfs[0].type", "\"velvet\""),
        (
            r#"{"bsdfs": [{"type": "lambert", "albedo": {"type": "noise"}}]}"#,
            "bsdfs[0].albedo",
            "unknown texture type `noise`",
        ),
        (r#"{"camera": {"type": "fisheye"}}"#, "camera", "unknown camera type `fisheye`"),
        (r#"{"bsdfs": [{"type": "conductor", "material": "Unobtainium"}]}"#, "bsdfs[0].material", "unknown metal"),
    ] {
        let (_dir, file) = common::write_scene(json);
        let err = scene::load(&file).unwrap_err().to_string();
        assert!(err.contains(&file.display().to_string()), "file in {err}");
        assert!(err.contains(path_in_error), "{path_in_error} in {err}");
        assert!(err.contains(value), "{value} in {err}");
    }
}

#[test]
fn bad_values_are_errors() {
    for (json, expected) in [
        (r#"{"camera": {"fov": "wide"}}"#, "camera.fov` = \"wide\": expected a number"),
        (r#"{"camera": {"fov": 180}}"#, "strictly between 0 and 180"),
        (r#"{"camera": {"resolution": [0, 10]}}"#, "from 1 to 65536"),
        (r#"{"camera": {"resolution": [10, 10, 10]}}"#, "expected 2 numbers, found 3"),
        (r#"{"renderer": {"spp": 0}}"#, "renderer.spp"),
        (r#"{"primitives": [{"type": "quad", "transform": {"scale": [1, 2]}}]}"#, "primitives[0].transform.scale"),
        (r#"{"primitives": [{"type": "quad", "power": 10, "transform": {"scale": 0}}]}"#, "zero area"),
        (
            r#"{"primitives": [{"type": "mesh", "file": "m.obj", "smooth": "yes"}]}"#,
            "primitives[0].smooth` = \"yes\": expected true or false",
        ),
        (r#"{"primitives": [{"type": "quad" "bsdf": "x"}]}"#, "line 1, column"),
    ] {
        let (dir, file) = common::write_scene(json);
        std::fs::write(dir.path().join("m.obj"), "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n").unwrap();
        let err = scene::load(&file).unwrap_err().to_string();
        assert!(err.contains(expected), "{expected} in {err}");
    }
}

#[test]
fn degenerate_cameras() {
    let (_dir, file) =
        common::write_scene(r#"{"camera": {"transform": {"position": [1, 2, 3], "look_at": [1, 2, 3]}}}"#);
    let err = scene::load(&file).unwrap_err().to_string();
    assert!(err.contains("`look_at` equals `position`") && err.contains("camera.transform"), "{err}");

    let (_dir, file) = common::write_scene(
        r#"{"camera": {"transform": {"position": [0, 5, 0], "look_at": [0, 0, 0], "up": [0, 1, 0]}}}"#,
    );
    let camera = scene::load(&file).unwrap().camera;
    let forward = (camera.look_at - camera.position).normalize();
    assert!(camera.up.is_finite() && (camera.up.length() - 1.0).abs() < 1e-12);
    assert!(forward.dot(camera.up).abs() < 1e-12, "up is made perpendicular to the view");
}

/// What the loader does not read is said, by JSON path, once per key (a key repeated over an
/// array's elements once, with its count); Tungsten's settings that quintet does not take over
/// are said with what quintet does instead; what Tungsten means is what quintet reads: `null`
/// an absorber, `forward` the pass-through, the `tent` filter and stratified samples by default;
/// and a scene without any light says it will render black.
#[test]
fn unread_keys_tungstens_defaults_and_unlit_scenes_are_said() {
    let scene = common::contract::load(
        r#"{"bsdfs": [{"name": "a", "type": "null"}, {"name": "b", "type": "forward"}, {"name": "c", "type": "lambert", "glow": 1}],
            "primitives": [
                {"type": "quad", "bsdf": "a", "backface_culling": true},
                {"type": "quad", "bsdf": "b", "backface_culling": false},
                {"type": "quad", "bsdf": "c", "transform": {"position": [0, 0, -1]}}
            ],
            "camera": {"tonemap": "filmic", "transform": {"position": [0, 0, 5], "look_at": [0, 0, 0]}},
            "renderer": {"spp": 8, "output_file": "x.png"},
            "lights": [{"type": "sun"}]}"#,
    );
    let said: Vec<String> = scene.approximations.iter().map(|a| format!("{}: {}", a.object, a.message)).collect();
    for expected in [
        "`bsdfs[2].glow`: quintet does not read this key",
        "`primitives[…].backface_culling` (2 places, first `primitives[0].backface_culling`)",
        "`camera.tonemap`: `filmic` is not applied",
        "`renderer.output_file`: Tungsten's own output and run control",
        "`renderer.adaptive_sampling` (Tungsten's default: on)",
        "`lights`: quintet does not read",
        "scene: no emitter and no environment: every frame renders black",
    ] {
        assert!(said.iter().any(|s| s.contains(expected)), "`{expected}` is said: {said:#?}");
    }
    assert!(!said.iter().any(|s| s.contains("renderer.spp") || s.contains("camera.transform")), "{said:#?}");
    assert!(matches!(scene.materials[0].bsdf, scene::Bsdf::Absorber));
    assert!(matches!(scene.materials[1].bsdf, scene::Bsdf::Forward));
    assert_eq!(scene.render.filter, scene::PixelFilter::Tent);
    assert!(scene.render.stratified);
    let lit = common::contract::load(&common::quad_scene(1.0, (8, 8), 60.0, 1.0));
    assert!(!lit.approximations.iter().any(|a| a.message.contains("renders black")), "{:?}", lit.approximations);
}
