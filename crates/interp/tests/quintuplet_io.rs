//! Reading quintuplets written per the frame data contract.

use std::path::Path;

use quintet_interp::exr_io::ExrWriter;
use quintet_interp::methods::Method;
use quintet_interp::quintuplet::Quintuplet;
use quintet_interp::synthetic::Scene;

fn close(a: &[f32], b: &[f32], tolerance: f32) -> bool {
    a.len() == b.len() && a.iter().zip(b).all(|(a, b)| a == b || (a - b).abs() <= tolerance * b.abs().max(1.0))
}

#[test]
fn saved_quintuplet_loads_back() {
    let dir = tempfile::tempdir().unwrap();
    let original = Scene::occluding_planes(40, 24, 2.0).quintuplet();
    original.save(dir.path()).unwrap();
    let loaded = Quintuplet::load(dir.path()).unwrap();
    assert_eq!((loaded.width(), loaded.height()), (40, 24));
    for i in 0..5 {
        let (a, b) = (loaded.frame(i), original.frame(i));
        // Half channels round to 11 significant bits; float and uint channels are exact.
        assert!(close(a.color.data(), b.color.data(), 1e-3), "frame {i} colour");
        assert!(close(a.albedo.data(), b.albedo.data(), 1e-3), "frame {i} albedo");
        assert!(close(a.normal.data(), b.normal.data(), 1e-3), "frame {i} normal");
        assert_eq!(a.depth, b.depth, "frame {i} depth");
        assert_eq!(a.id, b.id, "frame {i} id");
        assert_eq!(a.motion, b.motion, "frame {i} motion");
        assert!(a.motion[i].is_none());
    }
    let (from_file, _) = Method::AuxMv.run(&loaded, [0, 4], 2).unwrap();
    let (in_memory, _) = Method::AuxMv.run(&original, [0, 4], 2).unwrap();
    assert!(close(from_file.data(), in_memory.data(), 1e-2));
}

#[test]
fn missing_channel_names_file_and_channel() {
    let dir = tempfile::tempdir().unwrap();
    Scene::occluding_planes(8, 8, 1.0).quintuplet().save(dir.path()).unwrap();
    let broken = dir.path().join("frame_3.exr");
    ExrWriter::new(8, 8).half("R", &[0.0; 64]).half("G", &[0.0; 64]).half("B", &[0.0; 64]).write(&broken).unwrap();
    let error = format!("{:#}", Quintuplet::load(dir.path()).unwrap_err());
    assert!(error.contains("frame_3.exr") && error.contains("missing channel `albedo.R`"), "{error}");
}

#[test]
fn missing_directory_is_reported() {
    let error = format!("{:#}", Quintuplet::load(Path::new("/nonexistent/sample")).unwrap_err());
    assert!(error.contains("/nonexistent/sample/frame_0.exr"), "{error}");
}

#[test]
fn frames_of_different_sizes_are_rejected() {
    let mut frames = Scene::occluding_planes(8, 8, 1.0).quintuplet().into_frames();
    frames[4] = Scene::occluding_planes(9, 8, 1.0).quintuplet().into_frames().remove(4);
    let error = Quintuplet::new(frames).unwrap_err().to_string();
    assert!(error.contains("frame 4 is 9x8, frame 0 is 8x8"), "{error}");
}
