//! The repository and the FMUs stand on their own: no tracked file, and nothing the code generates
//! for an FMU (modelDescription.xml, documentation/index.html, the SSP system and the parameter
//! profiles), cites a document that users do not have (the project's former specification and
//! its private notes on the paper and on FMI behaviour) or a path outside the repository. What
//! they cite instead is docs/paper.md, docs/design.md and the other pages of docs/.
//!
//! Nothing is exempt. The forbidden patterns are assembled from pieces, so that this file itself
//! does not contain them; tests/python/test_self_contained.py checks the built archives in
//! target/fmu the same way.

use ifsmo_fmu::model::{
    controller::Controller, doc::index_html, plant::PlantModel, profiles, ssp,
    xml::model_description,
};
use std::path::Path;
use std::process::Command;

/// Substrings no file may contain (compared case-insensitively).
fn forbidden_substrings() -> Vec<String> {
    let spec = ["SP", "EC", ".md"].concat();
    vec![
        ["paper", "-notes"].concat(),
        ["fmi-", "behaviour"].concat(),
        ["motor-control-", "anchors"].concat(),
        ["..", "/shared"].concat(),
        ["shared", "/reference"].concat(),
        ["shared", "/paper"].concat(),
        spec,
    ]
}

fn is_word_char(c: Option<char>) -> bool {
    c.is_some_and(|c| c.is_alphanumeric() || c == '_')
}

/// Every finding in `text`: a forbidden substring, the capitalised name of the former
/// specification as a word (the way it was cited, with a section sign), or the absolute path of
/// the development machine's work directory (not the relative `fuzz/work/` inside the repository).
fn findings(text: &str) -> Vec<String> {
    let mut out = Vec::new();
    let lower = text.to_lowercase();
    for s in forbidden_substrings() {
        if lower.contains(&s.to_lowercase()) {
            out.push(format!("contains \"{s}\""));
        }
    }
    let word = ["SP", "EC"].concat();
    for (i, _) in text.match_indices(&word) {
        let before = text[..i].chars().next_back();
        let after = text[i + word.len()..].chars().next();
        if !is_word_char(before) && !is_word_char(after) {
            let line = text[..i].matches('\n').count() + 1;
            out.push(format!("line {line}: the word {word}"));
        }
    }
    let path = ["/wo", "rk/"].concat();
    for (i, _) in text.match_indices(&path) {
        let before = text[..i].chars().next_back();
        if !(is_word_char(before) || matches!(before, Some('.' | '-' | '/'))) {
            let line = text[..i].matches('\n').count() + 1;
            out.push(format!("line {line}: the absolute path {path}"));
        }
    }
    out
}

#[test]
fn the_checker_finds_what_it_must() {
    let cite = ["see ", "SP", "EC §", "5"].concat();
    assert_eq!(findings(&cite).len(), 1, "{cite}");
    assert_eq!(findings(&["(paper", "-notes 13)"].concat()).len(), 1);
    assert_eq!(findings(&["../", "shared/SP", "EC.md"].concat()).len(), 3);
    assert_eq!(findings(&["cd /wo", "rk/main"].concat()).len(), 1);
    // inside the repository, or other words: not findings
    assert!(findings("fuzz/work/ and SPECTRUM, SPECS, spec, docs/paper.md §7").is_empty());
}

#[test]
fn no_tracked_file_cites_a_document_outside_the_repository() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let out = Command::new("git")
        .args(["ls-files", "-z"])
        .current_dir(root)
        .output()
        .expect("this test needs git and a git checkout (it reads `git ls-files`)");
    assert!(
        out.status.success(),
        "git ls-files failed: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    let files: Vec<String> = out
        .stdout
        .split(|&b| b == 0)
        .filter(|s| !s.is_empty())
        .map(|s| String::from_utf8_lossy(s).into_owned())
        .collect();
    assert!(
        files.len() > 100,
        "git ls-files listed only {} files",
        files.len()
    );
    let mut bad = Vec::new();
    for f in &files {
        let path = root.join(f);
        // a tracked file deleted in the working tree has nothing to check
        let Ok(bytes) = std::fs::read(&path) else {
            continue;
        };
        for finding in findings(&String::from_utf8_lossy(&bytes)) {
            bad.push(format!("{f}: {finding}"));
        }
    }
    assert!(
        bad.is_empty(),
        "references outside the repository:\n{}",
        bad.join("\n")
    );
}

#[test]
fn generated_descriptions_documentation_and_profiles_stand_alone() {
    let mut texts = vec![
        (
            "IfsmoController modelDescription.xml".to_string(),
            model_description::<Controller>(),
        ),
        (
            "SpmsmPlant modelDescription.xml".to_string(),
            model_description::<PlantModel>(),
        ),
        (
            "IfsmoController documentation/index.html".to_string(),
            index_html::<Controller>(),
        ),
        (
            "SpmsmPlant documentation/index.html".to_string(),
            index_html::<PlantModel>(),
        ),
        (
            "ClosedLoop SystemStructure.ssd".to_string(),
            ssp::ssd("paper", 0.06),
        ),
    ];
    texts.extend(profiles::files());
    let mut bad = Vec::new();
    for (name, text) in &texts {
        for finding in findings(text) {
            bad.push(format!("{name}: {finding}"));
        }
    }
    assert!(
        bad.is_empty(),
        "references outside the FMUs:\n{}",
        bad.join("\n")
    );
}
