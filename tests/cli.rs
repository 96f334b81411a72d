//! The real binary, run as a user would.

use std::process::Command;

pub fn avplug(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_avplug")).args(args).output().expect("run avplug")
}

#[test]
#[cfg(feature = "native")]
fn selftest_reports_every_bridge_ok() {
    let out = avplug(&["selftest"]);
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(out.status.success(), "{stdout}\n{}", String::from_utf8_lossy(&out.stderr));
    for lib in ["octomap", "cgal", "opencv", "embree"] {
        assert!(stdout.lines().any(|l| l.starts_with(lib) && l.contains(" ok: ")), "no ok line for {lib}:\n{stdout}");
    }
}

#[test]
fn unknown_subcommands_fail_with_usage() {
    let out = avplug(&["no-such-command"]);
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("Usage"));
}
