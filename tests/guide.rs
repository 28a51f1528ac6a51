//! The user guide (`docs/guide/`, an mdBook) and README.md: every relative
//! link and image resolves to a file of the repository (and an `#anchor`
//! into a Markdown file to one of its headings, as mdBook numbers them),
//! every `{{#include …}}` names a file, and every chapter in
//! `docs/guide/src/` is listed in `SUMMARY.md` (a chapter left out of it
//! would not be in the built book). The checker is tested on small texts
//! with known broken links first, so that a checker that finds nothing
//! cannot pass unnoticed.

use std::collections::BTreeSet;
use std::path::{Path, PathBuf};

fn root() -> &'static Path {
    Path::new(env!("CARGO_MANIFEST_DIR"))
}

fn guide_src() -> PathBuf {
    root().join("docs/guide/src")
}

/// The text outside fenced code blocks, line by line, with inline code
/// spans blanked (links in code are examples, not links).
fn prose_lines(text: &str) -> Vec<String> {
    let mut out = Vec::new();
    let mut fenced = false;
    for line in text.lines() {
        if line.trim_start().starts_with("```") {
            fenced = !fenced;
            continue;
        }
        if fenced {
            continue;
        }
        let mut kept = String::new();
        let mut in_code = false;
        for ch in line.chars() {
            if ch == '`' {
                in_code = !in_code;
                kept.push('`');
            } else if !in_code {
                kept.push(ch);
            }
        }
        out.push(kept);
    }
    out
}

/// Link and image targets of `text`: what stands in `](…)`.
fn link_targets(text: &str) -> Vec<String> {
    let mut out = Vec::new();
    for line in prose_lines(text) {
        let mut rest = line.as_str();
        while let Some(i) = rest.find("](") {
            let after = &rest[i + 2..];
            let Some(end) = after.find(')') else { break };
            let target = after[..end].split_whitespace().next().unwrap_or("");
            out.push(target.to_string());
            rest = &after[end..];
        }
    }
    out
}

/// Paths named by `{{#include path}}` (an mdBook include; an anchor or
/// line range after a colon is dropped). Includes are read even in code
/// blocks, where mdBook expands them too.
fn include_targets(text: &str) -> Vec<String> {
    let mut out = Vec::new();
    let mut rest = text;
    while let Some(i) = rest.find("{{#include") {
        let after = &rest[i + "{{#include".len()..];
        let Some(end) = after.find("}}") else { break };
        let arg = after[..end].trim();
        out.push(arg.split(':').next().unwrap_or("").to_string());
        rest = &after[end..];
    }
    out
}

/// mdBook's id of a heading: lower case, letters, digits, `-` and `_`
/// kept, white space to `-`, the rest dropped (mdBook 0.4 `normalize_id`),
/// from the heading's text (code marks and link targets removed).
fn heading_id(heading: &str) -> String {
    let text = heading.trim_start_matches('#').trim();
    let mut plain = String::new();
    let mut rest = text;
    while let Some(i) = rest.find("](") {
        plain.push_str(&rest[..i]);
        rest = rest[i..].find(')').map_or("", |e| &rest[i + e + 1..]);
    }
    plain.push_str(rest);
    plain
        .chars()
        .filter_map(|c| {
            if c.is_alphanumeric() || c == '_' || c == '-' {
                Some(c.to_ascii_lowercase())
            } else if c.is_whitespace() {
                Some('-')
            } else {
                None
            }
        })
        .collect()
}

/// The ids of the headings of a Markdown text (outside code blocks; a
/// repeated id gets `-1`, `-2`, … as mdBook gives it).
fn heading_ids(text: &str) -> BTreeSet<String> {
    let mut ids = BTreeSet::new();
    let mut fenced = false;
    for line in text.lines() {
        if line.trim_start().starts_with("```") {
            fenced = !fenced;
        } else if !fenced && line.starts_with('#') {
            let id = heading_id(line);
            let mut unique = id.clone();
            let mut k = 1;
            while ids.contains(&unique) {
                unique = format!("{id}-{k}");
                k += 1;
            }
            ids.insert(unique);
        }
    }
    ids
}

/// What is wrong with the links and includes of the Markdown file `file`
/// (text `text`), relative to its folder; each line names file and target.
fn broken_links(file: &Path, text: &str) -> Vec<String> {
    let dir = file.parent().unwrap_or(Path::new("."));
    let mut bad = Vec::new();
    for target in link_targets(text) {
        if target.is_empty() || target.contains("://") || target.starts_with("mailto:") {
            continue;
        }
        let (path, anchor) = target.split_once('#').unwrap_or((target.as_str(), ""));
        let dest = dir.join(path);
        if !path.is_empty() && !dest.exists() {
            bad.push(format!("{}: link to {target}: no such file", file.display()));
            continue;
        }
        if !anchor.is_empty() && (path.is_empty() || dest.extension().is_some_and(|e| e == "md")) {
            let dest_text = if path.is_empty() {
                text.to_string()
            } else {
                std::fs::read_to_string(&dest).unwrap_or_default()
            };
            if !heading_ids(&dest_text).contains(anchor) {
                bad.push(format!("{}: link to {target}: no heading #{anchor}", file.display()));
            }
        }
    }
    for target in include_targets(text) {
        if !dir.join(&target).is_file() {
            bad.push(format!("{}: include of {target}: no such file", file.display()));
        }
    }
    bad
}

/// Chapters (`*.md` in `src`, but `SUMMARY.md`) missing from the summary
/// text, and summary entries naming no file.
fn summary_problems(src: &Path, summary: &str) -> Vec<String> {
    let listed: BTreeSet<String> = link_targets(summary).into_iter().collect();
    let mut bad = Vec::new();
    let mut files: Vec<_> = std::fs::read_dir(src)
        .map(|d| d.flatten().map(|e| e.path()).collect())
        .unwrap_or_else(|_| Vec::new());
    files.sort();
    for f in files {
        let name = f.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default();
        if name.ends_with(".md") && name != "SUMMARY.md" && !listed.contains(&name) {
            bad.push(format!("chapter {name} is not in SUMMARY.md"));
        }
    }
    for l in &listed {
        if !src.join(l).is_file() {
            bad.push(format!("SUMMARY.md lists {l}, which does not exist"));
        }
    }
    bad
}

#[test]
fn the_checker_finds_broken_links_and_ignores_code() {
    let file = guide_src().join("checker-test.md");
    let text = "# A title\n\n## `evolve` on a network\n\nSee [ok](evolve.md), [ok too](#a-title),\n\
        [ok anchor](evolve.md#evolve-on-a-network), [gone](no-such-chapter.md),\n\
        [bad anchor](#nowhere), ![gone](figures/none.png), [web](https://example.org/x.md).\n\
        `[code](not-a-link.md)`\n```\n[fenced](not-a-link-either.md)\n```\n\
        {{#include ../../no-such-file.md}}\n";
    let bad = broken_links(&file, text);
    assert_eq!(bad.len(), 4, "{bad:#?}");
    for want in ["no-such-chapter.md", "#nowhere", "figures/none.png", "no-such-file.md"] {
        assert!(bad.iter().any(|b| b.contains(want)), "{want} not reported: {bad:#?}");
    }
    assert!(heading_ids(text).contains("evolve-on-a-network"));
    assert_eq!(
        heading_id("## Running on a cluster: Slurm and HyperQueue"),
        "running-on-a-cluster-slurm-and-hyperqueue"
    );
}

#[test]
fn the_checker_finds_a_chapter_missing_from_the_summary() {
    let summary = "# Summary\n\n[Introduction](introduction.md)\n- [Gone](gone.md)\n";
    let bad = summary_problems(&guide_src(), summary);
    assert!(bad.iter().any(|b| b.contains("evolve.md is not in SUMMARY.md")), "{bad:#?}");
    assert!(bad.iter().any(|b| b.contains("lists gone.md")), "{bad:#?}");
    assert!(!bad.iter().any(|b| b.contains("introduction.md")), "{bad:#?}");
}

#[test]
fn every_chapter_is_in_the_summary() {
    let src = guide_src();
    let summary = std::fs::read_to_string(src.join("SUMMARY.md")).expect("docs/guide/src/SUMMARY.md");
    let bad = summary_problems(&src, &summary);
    assert!(bad.is_empty(), "{}", bad.join("\n"));
}

#[test]
fn every_relative_link_of_the_guide_and_readme_resolves() {
    let mut files = vec![root().join("README.md")];
    let mut chapters: Vec<_> =
        std::fs::read_dir(guide_src()).expect("docs/guide/src").flatten().map(|e| e.path()).collect();
    chapters.retain(|p| p.extension().is_some_and(|e| e == "md"));
    chapters.sort();
    assert!(chapters.len() >= 20, "only {} chapters", chapters.len());
    files.extend(chapters);
    let mut bad = Vec::new();
    let mut links = 0;
    for f in &files {
        let text = std::fs::read_to_string(f).unwrap();
        links += link_targets(&text).len();
        bad.extend(broken_links(f, &text));
    }
    assert!(links >= 50, "only {links} links found: is the checker reading the files?");
    assert!(bad.is_empty(), "{} broken links:\n{}", bad.len(), bad.join("\n"));
}

#[test]
fn readme_links_into_every_chapter_of_the_guide() {
    let readme = std::fs::read_to_string(root().join("README.md")).unwrap();
    let linked: BTreeSet<String> = link_targets(&readme).into_iter().collect();
    let summary = std::fs::read_to_string(guide_src().join("SUMMARY.md")).unwrap();
    // The included documents are linked from README directly (docs/*.md).
    let missing: Vec<_> = link_targets(&summary)
        .into_iter()
        .filter(|c| !["certificate.md", "validation-report.md"].contains(&c.as_str()))
        .filter(|c| !linked.contains(&format!("docs/guide/src/{c}")))
        .collect();
    assert!(missing.is_empty(), "README does not link these guide chapters: {missing:?}");
}
