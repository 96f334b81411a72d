//! The README's and docs' command examples, run as a reader would run them.
//!
//! Every ```console block of README.md and docs/*.md is a trycmd case: its
//! `$ avplug ...` commands run in order in a sandbox that holds copies of the
//! repository's `scenes/`, `assets/` and `docs/results/`, and what each
//! prints must match what the block shows (`[..]` and `...` stand for what
//! varies between runs: timings, temporary paths). The commands of ```sh
//! blocks take minutes (whole tables) and are only parsed: each runs with
//! `--help` appended, which clap answers after checking every option and
//! value before it.

use std::path::{Path, PathBuf};

use crate::support::{repo, test_cache_dir};

/// The documentation files whose examples are checked.
fn documents() -> Vec<PathBuf> {
    let mut docs = vec![repo("README.md")];
    let mut pages: Vec<PathBuf> = std::fs::read_dir(repo("docs"))
        .expect("docs/")
        .map(|e| e.expect("docs/ entry").path())
        .filter(|p| p.extension().is_some_and(|e| e == "md"))
        .collect();
    pages.sort();
    docs.extend(pages);
    docs
}

fn copy_tree(from: &Path, to: &Path) {
    std::fs::create_dir_all(to).unwrap();
    for entry in std::fs::read_dir(from).unwrap() {
        let entry = entry.unwrap();
        let target = to.join(entry.file_name());
        if entry.file_type().unwrap().is_dir() {
            copy_tree(&entry.path(), &target);
        } else {
            std::fs::copy(entry.path(), &target).unwrap();
        }
    }
}

/// The fenced blocks of `text` whose info string is `lang`, as their lines.
fn blocks<'a>(text: &'a str, lang: &str) -> Vec<Vec<&'a str>> {
    let mut out = Vec::new();
    let mut current: Option<Vec<&str>> = None;
    for line in text.lines() {
        match &mut current {
            None if line.trim_start().starts_with("```") && line.trim_start().trim_start_matches('`') == lang => {
                current = Some(Vec::new())
            }
            Some(block) if line.trim_start().starts_with("```") => {
                out.push(std::mem::take(block));
                current = None;
            }
            Some(block) => block.push(line),
            None => {}
        }
    }
    out
}

/// `text` with an empty line after each command's output in ```console
/// blocks: trycmd drops the last newline of an expected output (so that an
/// output without one can be written), while the docs show what a terminal
/// shows, every line ended.
fn with_final_newlines(text: &str) -> String {
    let mut out = String::new();
    let mut in_console = false;
    let mut after_command = false;
    for line in text.lines() {
        let fence = line.trim_start().starts_with("```");
        if in_console && (fence || line.starts_with("$ ")) && after_command {
            out.push('\n');
        }
        if fence {
            in_console = !in_console && line.trim_start().trim_start_matches('`') == "console";
            after_command = false;
        } else if in_console && line.starts_with("$ ") {
            after_command = true;
        }
        out.push_str(line);
        out.push('\n');
    }
    out
}

#[test]
fn console_examples_print_what_the_docs_show() {
    let root = tempfile::Builder::new().prefix("docs-").tempdir_in(env!("CARGO_TARGET_TMPDIR")).unwrap();
    let mut cases = 0;
    for doc in documents() {
        let text = std::fs::read_to_string(&doc).unwrap();
        if blocks(&text, "console").is_empty() {
            continue;
        }
        let name = doc.file_name().unwrap().to_string_lossy().to_string();
        let case = root.path().join(&name);
        std::fs::write(&case, with_final_newlines(&text)).unwrap();
        // trycmd runs a case in a copy of `<case>.in/` when `<case>.out/`
        // exists (and compares the files it names: none).
        let template = case.with_extension("in");
        for dir in ["scenes", "assets", "docs/results"] {
            copy_tree(&repo(dir), &template.join(dir));
        }
        std::fs::create_dir_all(case.with_extension("out")).unwrap();
        cases += 1;
    }
    assert!(cases > 0, "no ```console block in README.md or docs/");
    trycmd::TestCases::new()
        .register_bin("avplug", Path::new(env!("CARGO_BIN_EXE_avplug")))
        .env("AVPLUG_CACHE", test_cache_dir().display().to_string())
        .env("RUST_LOG", "off")
        // Errors as a user sees them, without anyhow's backtrace.
        .env("RUST_BACKTRACE", "0")
        .env("RUST_LIB_BACKTRACE", "0")
        .env("NO_COLOR", "1")
        .case(root.path().join("*.md"))
        .run();
}

#[test]
fn long_command_examples_parse() {
    let mut checked = 0;
    for doc in documents() {
        let text = std::fs::read_to_string(&doc).unwrap();
        for block in blocks(&text, "sh") {
            for line in block {
                let line = line.trim();
                let Some(args) = line
                    .strip_prefix("avplug ")
                    .or_else(|| line.split_once("cargo run --release -- ").map(|(_, rest)| rest))
                else {
                    continue;
                };
                let words =
                    shlex::split(args).unwrap_or_else(|| panic!("{}: unbalanced quotes in `{line}`", doc.display()));
                // The command, without the redirections and commands a shell line adds.
                let args: Vec<String> = words
                    .into_iter()
                    .take_while(|w| !matches!(w.as_str(), ">" | ">>" | "2>" | "|" | "&&" | ";" | "&"))
                    .collect();
                let out = crate::support::avplug_command().args(&args).arg("--help").output().unwrap();
                assert!(
                    out.status.success(),
                    "{}: `avplug {}` does not parse:\n{}",
                    doc.display(),
                    args.join(" "),
                    String::from_utf8_lossy(&out.stderr)
                );
                checked += 1;
            }
        }
    }
    assert!(checked > 0, "no avplug command in a ```sh block of README.md or docs/");
}
