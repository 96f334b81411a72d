//! The camera model and depth images, depth noise, and recorded frames on disk.

use avplug::geometry::look_at;
use avplug::sensor::frames::{read_frame, read_npy_f32, read_recorded_frame, write_frame, write_npy_f32, DepthFormats};
use avplug::sensor::Frame;
use avplug::sensor::{DepthImage, DepthNoise, Intrinsics};
use nalgebra::{Point3, Vector3};

use crate::support::view;

#[test]
fn look_at_has_no_roll_and_points_at_target() {
    let eye = Point3::new(0.6, 0.0, 0.3);
    let pose = look_at(&eye, &Point3::origin(), &Vector3::x()).unwrap();
    let z = pose.rotation * Vector3::z();
    assert!((z - (Point3::origin() - eye).normalize()).norm() < 1e-12);
    // Image x (right) stays horizontal: no roll.
    assert!((pose.rotation * Vector3::x()).z.abs() < 1e-12);
    // Image up (-y) has a positive world z component.
    assert!((pose.rotation * -Vector3::y()).z > 0.0);
}

#[test]
fn deprojecting_a_flat_depth_image_gives_the_plane() {
    let k = Intrinsics::default();
    let eye = Point3::new(0.0, 0.0, 0.5);
    let pose = look_at(&eye, &Point3::origin(), &Vector3::x()).unwrap();
    let depth = DepthImage { width: k.width, height: k.height, depth: vec![0.5; k.width * k.height] };
    let pts = depth.deproject(&k, &pose, None).unwrap();
    assert_eq!(pts.len(), k.width * k.height);
    assert!(pts.iter().all(|p| p.z.abs() < 1e-6));
}

#[test]
fn nan_depth_is_an_error_naming_the_pixel() {
    let k = Intrinsics { width: 4, height: 2, ..Intrinsics::default() };
    let mut depth = DepthImage { width: 4, height: 2, depth: vec![1.0; 8] };
    depth.depth[5] = f32::NAN;
    let pose = nalgebra::Isometry3::identity();
    let err = depth.deproject(&k, &pose, None).unwrap_err().to_string();
    assert!(err.contains("pixel (1, 1)"), "{err}");
}

// ---------------------------------------------------------------- noise

#[test]
fn depth_noise_grows_with_depth_squared_and_drops_pixels() {
    let noise = DepthNoise { dropout: 0.0, edge_dropout: 0.0, ..DepthNoise::default() };
    for z in [0.5f32, 1.0, 2.0] {
        let flat = DepthImage { width: 400, height: 250, depth: vec![z; 100_000] };
        let noisy = noise.apply(&flat, 9).unwrap();
        let n = noisy.depth.len() as f64;
        let mean = noisy.depth.iter().map(|d| *d as f64).sum::<f64>() / n;
        let sd = (noisy.depth.iter().map(|d| (*d as f64 - mean).powi(2)).sum::<f64>() / n).sqrt();
        let expected = noise.sigma(z as f64);
        assert!((mean - z as f64).abs() < 5.0 * expected / n.sqrt() + 1e-6, "mean {mean} at {z}");
        assert!((sd / expected - 1.0).abs() < 0.03, "sd {sd} vs {expected} at {z}");
    }
    assert!((noise.sigma(2.0) - (0.0012 + 0.0019 * 1.6f64.powi(2))).abs() < 1e-12);
    // Dropout: random everywhere, more on edges; the same seed gives the same frame.
    let dropping = DepthNoise { dropout: 0.1, edge_dropout: 1.0, ..DepthNoise::default() };
    let mut step = vec![1.0f32; 100 * 100];
    for (i, d) in step.iter_mut().enumerate() {
        if i % 100 >= 50 {
            *d = 1.5;
        }
    }
    let image = DepthImage { width: 100, height: 100, depth: step };
    let a = dropping.apply(&image, 1).unwrap();
    assert_eq!(a, dropping.apply(&image, 1).unwrap());
    assert_ne!(a, dropping.apply(&image, 2).unwrap());
    for row in 0..100 {
        assert_eq!(a.depth[row * 100 + 49], 0.0);
        assert_eq!(a.depth[row * 100 + 50], 0.0);
    }
    let interior: Vec<f32> = (0..100 * 100).filter(|i| (i % 100) < 40).map(|i| a.depth[i]).collect();
    let dropped = interior.iter().filter(|d| **d == 0.0).count() as f64 / interior.len() as f64;
    assert!((dropped - 0.1).abs() < 0.02, "dropout {dropped}");
    assert!(DepthNoise { dropout: 1.5, ..DepthNoise::default() }.apply(&image, 0).is_err());
}

// ---------------------------------------------------------------- recorded frames

fn small_frame() -> Frame {
    let intrinsics = Intrinsics { width: 4, height: 3, fx: 10.0, fy: 11.0, cx: 1.5, cy: 1.0 };
    let depth = vec![0.0, 0.5, 0.75, 1.0, 1.25, 1.2345, 0.0, 2.0, 3.0, 4.0, 0.001, 65.0];
    let mask = depth.iter().map(|d| *d > 1.0).collect();
    let world_from_camera = view(30.0, 10.0).pose().unwrap();
    Frame { intrinsics, world_from_camera, depth: DepthImage { width: 4, height: 3, depth }, target_mask: mask }
}

#[test]
fn frames_round_trip_through_png_and_npy() {
    let dir = tempfile::tempdir().unwrap();
    let frame = small_frame();
    write_frame(dir.path(), &frame, DepthFormats::default()).unwrap();
    let back = read_frame(dir.path()).unwrap();
    // depth.npy is read when present: exact.
    assert_eq!(back.depth, frame.depth);
    assert_eq!(back.target_mask, frame.target_mask);
    assert_eq!(back.intrinsics, frame.intrinsics);
    assert!((back.world_from_camera.to_homogeneous() - frame.world_from_camera.to_homogeneous()).abs().max() < 1e-12);
    // PNG only: millimetres.
    std::fs::remove_file(dir.path().join("depth.npy")).unwrap();
    let back = read_frame(dir.path()).unwrap();
    for (a, b) in back.depth.depth.iter().zip(&frame.depth.depth) {
        assert!((a - b).abs() <= 0.0005 + 1e-6, "{a} vs {b}");
        assert_eq!(*a == 0.0, *b == 0.0);
    }
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.path().join("camera.json")).unwrap()).unwrap();
    for key in ["width", "height", "fx", "fy", "cx", "cy", "T_world_camera"] {
        assert!(json.get(key).is_some(), "camera.json lacks {key}");
    }
    let (shape, values) = {
        write_npy_f32(&dir.path().join("x.npy"), 3, 4, &frame.depth.depth).unwrap();
        read_npy_f32(&dir.path().join("x.npy")).unwrap()
    };
    assert_eq!(shape, (3, 4));
    assert_eq!(values, frame.depth.depth);
    // The header is numpy's: magic, version 1.0, 64-byte aligned.
    let bytes = std::fs::read(dir.path().join("x.npy")).unwrap();
    assert_eq!(&bytes[..8], b"\x93NUMPY\x01\x00");
    let header_len = u16::from_le_bytes([bytes[8], bytes[9]]) as usize;
    assert_eq!((10 + header_len) % 64, 0);
    assert!(std::str::from_utf8(&bytes[10..10 + header_len]).unwrap().contains("'shape': (3, 4)"));
}

#[test]
fn bad_frames_get_errors_naming_the_file_and_pixel() {
    let dir = tempfile::tempdir().unwrap();
    let mut frame = small_frame();
    write_frame(dir.path(), &frame, DepthFormats::default()).unwrap();
    // A sensor's NaN is no return, not an error.
    frame.depth.depth[5] = f32::NAN;
    write_npy_f32(&dir.path().join("depth.npy"), 3, 4, &frame.depth.depth).unwrap();
    let recorded = read_recorded_frame(dir.path()).unwrap();
    assert_eq!(recorded.depth.depth[5], DepthImage::NO_RETURN);
    assert_eq!(recorded.invalid_depth_pixels, 3, "NaN plus the two zeros");
    write_npy_f32(&dir.path().join("depth.npy"), 4, 3, &small_frame().depth.depth).unwrap();
    let err = read_frame(dir.path()).unwrap_err().to_string();
    assert!(err.contains("depth.npy") && err.contains("3x4") && err.contains("4x3"), "{err}");
    std::fs::remove_file(dir.path().join("depth.npy")).unwrap();
    image::GrayImage::new(4, 3).save(dir.path().join("depth.png")).unwrap();
    let err = read_frame(dir.path()).unwrap_err().to_string();
    assert!(err.contains("depth.png") && err.contains("16-bit"), "{err}");
    write_frame(dir.path(), &small_frame(), DepthFormats { png: true, npy: false }).unwrap();
    image::GrayImage::new(5, 3).save(dir.path().join("mask.png")).unwrap();
    let err = read_frame(dir.path()).unwrap_err().to_string();
    assert!(err.contains("mask.png") && err.contains("5x3"), "{err}");
    let cam = dir.path().join("camera.json");
    std::fs::write(&cam, r#"{"width": 4, "height": 3, "fx": 10, "fy": 10, "cx": 1, "cy": 1, "T_world_camera": [[2,0,0,0],[0,1,0,0],[0,0,1,0],[0,0,0,1]]}"#).unwrap();
    let err = read_frame(dir.path()).unwrap_err().to_string();
    assert!(err.contains("camera.json") && err.contains("T_world_camera"), "{err}");
}

/// A `.npy` file with the given header fields and data bytes (format 1.0, or
/// 2.0 with `wide`).
pub fn npy_bytes(descr: &str, fortran: bool, shape: &str, data: &[u8], wide: bool) -> Vec<u8> {
    let fortran = if fortran { "True" } else { "False" };
    let mut header = format!("{{'descr': '{descr}', 'fortran_order': {fortran}, 'shape': {shape}, }}");
    let before = if wide { 12 } else { 10 };
    header.push_str(&" ".repeat((64 - (before + header.len() + 1) % 64) % 64));
    header.push('\n');
    let mut bytes = b"\x93NUMPY".to_vec();
    if wide {
        bytes.extend_from_slice(&[2, 0]);
        bytes.extend_from_slice(&(header.len() as u32).to_le_bytes());
    } else {
        bytes.extend_from_slice(&[1, 0]);
        bytes.extend_from_slice(&(header.len() as u16).to_le_bytes());
    }
    bytes.extend_from_slice(header.as_bytes());
    bytes.extend_from_slice(data);
    bytes
}

#[test]
fn npy_depth_reads_float32_and_float64_in_either_byte_order() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("d.npy");
    let values: Vec<f64> = (0..6).map(|i| 0.25 * f64::from(i) + 0.1).collect();
    let expected: Vec<f32> = values.iter().map(|&v| v as f32).collect();
    let cases: [(&str, Vec<u8>, bool); 5] = [
        ("<f4", expected.iter().flat_map(|v| v.to_le_bytes()).collect(), false),
        (">f4", expected.iter().flat_map(|v| v.to_be_bytes()).collect(), false),
        ("<f8", values.iter().flat_map(|v| v.to_le_bytes()).collect(), false),
        (">f8", values.iter().flat_map(|v| v.to_be_bytes()).collect(), false),
        ("<f4", expected.iter().flat_map(|v| v.to_le_bytes()).collect(), true),
    ];
    for (descr, data, wide) in cases {
        std::fs::write(&path, npy_bytes(descr, false, "(2, 3)", &data, wide)).unwrap();
        let (shape, read) = read_npy_f32(&path).unwrap();
        assert_eq!(shape, (2, 3), "{descr}");
        assert_eq!(read, expected, "{descr}");
    }
    let f4: Vec<u8> = expected.iter().flat_map(|v| v.to_le_bytes()).collect();
    let bad: [(Vec<u8>, &str); 5] = [
        (npy_bytes("<i4", false, "(2, 3)", &f4, false), "dtype"),
        (npy_bytes("<f4", true, "(2, 3)", &f4, false), "Fortran"),
        (npy_bytes("<f4", false, "(6,)", &f4, false), "not 2-D"),
        (npy_bytes("<f4", false, "(2, 3)", &f4[..20], false), "data bytes"),
        (b"PK\x03\x04 not an npy file".to_vec(), "magic"),
    ];
    for (bytes, what) in bad {
        std::fs::write(&path, bytes).unwrap();
        let err = read_npy_f32(&path).unwrap_err().to_string();
        assert!(err.contains("d.npy") && err.contains(what), "{what}: {err}");
    }
}
