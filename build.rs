//! Build script: probe the four native libraries and compile one C++ shim per
//! library (in parallel, and only when that shim's inputs changed).
//!
//! Probing order for each library: an explicit `<NAME>_DIR` environment
//! override (`OCTOMAP_DIR`, `CGAL_DIR`, `OPENCV_DIR`, `EMBREE_DIR`, each with
//! `include/` and `lib/` below it), then pkg-config where Debian ships a `.pc`,
//! then the known Debian paths. A missing library stops the build with the
//! Debian package that provides it.
//!
//! With `--no-default-features` (no `native` feature) nothing native is built.

use std::collections::hash_map::DefaultHasher;
use std::env;
use std::fs;
use std::hash::{Hash, Hasher};
use std::path::{Path, PathBuf};

/// What a probe found: where the headers are and what to link.
#[derive(Debug, Default, Hash)]
struct Probe {
    include_dirs: Vec<PathBuf>,
    link_dirs: Vec<PathBuf>,
    /// Dynamic libraries, in link order (dependents before dependencies).
    libs: Vec<String>,
    /// Extra compiler flags the library needs.
    flags: Vec<String>,
}

struct NativeLib {
    /// Short name; also names `src/ffi/<name>.rs` and `cpp/<name>.{h,cc}`.
    name: &'static str,
    /// Environment variable that overrides the probe.
    env_dir: &'static str,
    /// Debian packages that provide it.
    debian: &'static str,
    probe: fn(&NativeLib) -> Result<Probe, String>,
}

const LIBS: &[NativeLib] = &[
    NativeLib { name: "octomap", env_dir: "OCTOMAP_DIR", debian: "liboctomap-dev", probe: probe_octomap },
    NativeLib {
        name: "cgal",
        env_dir: "CGAL_DIR",
        debian: "libcgal-dev libgmp-dev libmpfr-dev libboost-dev",
        probe: probe_cgal,
    },
    NativeLib { name: "opencv", env_dir: "OPENCV_DIR", debian: "libopencv-imgproc-dev", probe: probe_opencv },
    NativeLib { name: "embree", env_dir: "EMBREE_DIR", debian: "libembree-dev", probe: probe_embree },
];

fn main() {
    println!("cargo:rerun-if-changed=build.rs");
    if env::var_os("CARGO_FEATURE_NATIVE").is_none() {
        return;
    }
    for lib in LIBS {
        println!("cargo:rerun-if-env-changed={}", lib.env_dir);
    }
    println!("cargo:rerun-if-env-changed=CXX");
    println!("cargo:rerun-if-env-changed=CXXFLAGS");
    // OctoMap's headers carry no version number; its pkg-config file does
    // (empty when the library was found another way).
    let octomap_version = pkg_config::Config::new()
        .cargo_metadata(false)
        .env_metadata(false)
        .probe("octomap")
        .map(|l| l.version)
        .unwrap_or_default();
    println!("cargo:rustc-env=AVPLUG_OCTOMAP_VERSION={octomap_version}");

    let out_dir = PathBuf::from(env::var("OUT_DIR").expect("cargo sets OUT_DIR"));
    let mut probes = Vec::new();
    let mut missing = Vec::new();
    for lib in LIBS {
        match (lib.probe)(lib) {
            Ok(p) => probes.push(p),
            Err(why) => missing.push(format!(
                "  {}: {why}\n    install it with: apt-get install -y --no-install-recommends {}\n    or point {} at a prefix with include/ and lib/",
                lib.name, lib.debian, lib.env_dir
            )),
        }
    }
    if !missing.is_empty() {
        eprintln!(
            "\navplug needs native libraries that were not found:\n{}\n(or run scripts/setup.sh, which installs all of them; \
             build without them with --no-default-features)\n",
            missing.join("\n")
        );
        std::process::exit(1);
    }

    // Code generation is cheap and sequential; compiling is what takes time
    // (the CGAL shim alone ~30 s), so the four compiles run on their own threads
    // and a shim whose inputs did not change is not compiled again.
    let mut jobs = Vec::new();
    for (lib, probe) in LIBS.iter().zip(&probes) {
        let bridge = format!("src/ffi/{}.rs", lib.name);
        let shim = format!("cpp/{}.cc", lib.name);
        let header = format!("cpp/{}.h", lib.name);
        for f in [&bridge, &shim, &header] {
            println!("cargo:rerun-if-changed={f}");
        }
        let mut build = cxx_build::bridge(&bridge);
        build
            .file(&shim)
            .std("c++17")
            .cargo_metadata(false)
            // Optimised shims even in dev builds: an -O0 octree insert is ~10x slower.
            .opt_level(2)
            .define("NDEBUG", None)
            .warnings(false)
            .includes(&probe.include_dirs);
        for flag in &probe.flags {
            build.flag(flag);
        }
        let stamp = stamp_of(&[&bridge, &shim, &header], probe);
        let archive = out_dir.join(format!("libavplug_{}.a", lib.name));
        let stamp_file = out_dir.join(format!("avplug_{}.stamp", lib.name));
        let fresh = archive.exists() && fs::read_to_string(&stamp_file).ok().as_deref() == Some(stamp.as_str());
        if !fresh {
            jobs.push((lib.name, build, stamp_file, stamp));
        }
    }

    let failures: Vec<String> = std::thread::scope(|s| {
        let handles: Vec<_> = jobs
            .into_iter()
            .map(|(name, build, stamp_file, stamp)| {
                s.spawn(move || match build.try_compile(&format!("avplug_{name}")) {
                    Ok(()) => fs::write(&stamp_file, stamp).map_err(|e| format!("{name}: cannot write stamp: {e}")),
                    Err(e) => Err(format!("{name} shim (cpp/{name}.cc) failed to compile: {e}")),
                })
            })
            .collect();
        handles.into_iter().filter_map(|h| h.join().expect("compile thread panicked").err()).collect()
    });
    if !failures.is_empty() {
        eprintln!("\n{}\n", failures.join("\n"));
        std::process::exit(1);
    }

    // Link lines in a fixed order: each shim before the libraries it uses.
    println!("cargo:rustc-link-search=native={}", out_dir.display());
    for (lib, probe) in LIBS.iter().zip(&probes) {
        println!("cargo:rustc-link-lib=static=avplug_{}", lib.name);
        for dir in &probe.link_dirs {
            println!("cargo:rustc-link-search=native={}", dir.display());
        }
        for l in &probe.libs {
            println!("cargo:rustc-link-lib={l}");
        }
    }
    println!("cargo:rustc-link-lib=stdc++");
}

/// Hash of everything that determines a shim's object code.
fn stamp_of(files: &[&str], probe: &Probe) -> String {
    let mut h = DefaultHasher::new();
    for f in files {
        fs::read(f).unwrap_or_default().hash(&mut h);
    }
    probe.hash(&mut h);
    for var in ["CXX", "CXXFLAGS", "PROFILE", "TARGET"] {
        env::var(var).ok().hash(&mut h);
    }
    env!("CARGO_PKG_VERSION").hash(&mut h);
    format!("{:016x}", h.finish())
}

/// `<NAME>_DIR` override: `include/` and `lib/` below it.
fn env_prefix(lib: &NativeLib) -> Option<(PathBuf, PathBuf)> {
    let dir = PathBuf::from(env::var_os(lib.env_dir)?);
    Some((dir.join("include"), dir.join("lib")))
}

fn require(path: &Path) -> Result<(), String> {
    if path.exists() {
        Ok(())
    } else {
        Err(format!("{} not found", path.display()))
    }
}

fn probe_octomap(lib: &NativeLib) -> Result<Probe, String> {
    let libs = vec!["octomap".to_string(), "octomath".to_string()];
    if let Some((inc, libdir)) = env_prefix(lib) {
        require(&inc.join("octomap/octomap.h"))?;
        return Ok(Probe { include_dirs: vec![inc], link_dirs: vec![libdir], libs, ..Default::default() });
    }
    if let Ok(pc) = pkg_config::Config::new().cargo_metadata(false).probe("octomap") {
        return Ok(Probe {
            include_dirs: pc.include_paths,
            link_dirs: pc.link_paths,
            libs: pc.libs,
            ..Default::default()
        });
    }
    require(Path::new("/usr/include/octomap/octomap.h"))?;
    Ok(Probe { libs, ..Default::default() })
}

fn probe_cgal(lib: &NativeLib) -> Result<Probe, String> {
    // Header-only; the exact kernel needs GMP/MPFR and interval arithmetic
    // needs the rounding mode to be honoured.
    let (inc, link_dirs) = match env_prefix(lib) {
        Some((inc, libdir)) => (inc, vec![libdir]),
        None => (PathBuf::from("/usr/include"), vec![]),
    };
    require(&inc.join("CGAL/minkowski_sum_2.h"))?;
    // Dependencies may sit under the override prefix, in /usr/include, or in
    // the multiarch include directory (Debian puts gmp.h there).
    for dep in ["boost/version.hpp", "gmp.h", "mpfr.h"] {
        let candidates = [inc.join(dep), Path::new("/usr/include").join(dep), multiarch_include().join(dep)];
        if !candidates.iter().any(|c| c.exists()) {
            return Err(format!(
                "{dep} not found (looked in {})",
                candidates.map(|c| c.display().to_string()).join(", ")
            ));
        }
    }
    Ok(Probe {
        include_dirs: vec![inc],
        link_dirs,
        libs: vec!["mpfr".into(), "gmp".into()],
        flags: vec!["-frounding-math".into()],
    })
}

fn multiarch_include() -> PathBuf {
    let arch = env::var("CARGO_CFG_TARGET_ARCH").unwrap_or_else(|_| "x86_64".into());
    PathBuf::from(format!("/usr/include/{arch}-linux-gnu"))
}

fn probe_opencv(lib: &NativeLib) -> Result<Probe, String> {
    // Only core + imgproc, whatever the .pc lists (it lists all modules).
    let libs = vec!["opencv_imgproc".to_string(), "opencv_core".to_string()];
    if let Some((inc, libdir)) = env_prefix(lib) {
        let inc = if inc.join("opencv4").exists() { inc.join("opencv4") } else { inc };
        require(&inc.join("opencv2/imgproc.hpp"))?;
        return Ok(Probe { include_dirs: vec![inc], link_dirs: vec![libdir], libs, ..Default::default() });
    }
    if let Ok(pc) = pkg_config::Config::new().cargo_metadata(false).probe("opencv4") {
        return Ok(Probe { include_dirs: pc.include_paths, link_dirs: pc.link_paths, libs, ..Default::default() });
    }
    let inc = PathBuf::from("/usr/include/opencv4");
    require(&inc.join("opencv2/imgproc.hpp"))?;
    Ok(Probe { include_dirs: vec![inc], libs, ..Default::default() })
}

fn probe_embree(lib: &NativeLib) -> Result<Probe, String> {
    // Embree 3 ships no .pc on Debian.
    let libs = vec!["embree3".to_string()];
    if let Some((inc, libdir)) = env_prefix(lib) {
        require(&inc.join("embree3/rtcore.h"))?;
        return Ok(Probe { include_dirs: vec![inc], link_dirs: vec![libdir], libs, ..Default::default() });
    }
    require(Path::new("/usr/include/embree3/rtcore.h"))?;
    Ok(Probe { libs, ..Default::default() })
}
