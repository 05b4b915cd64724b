//! What README.md tells a user holds: every figure it states is the code's own value or the measured one
//! in docs/benchmarks.md (where each bench's output is kept with its machine and date), and it stays one
//! screen of prose: at most 150 lines, no issue numbers.

use std::process::Command;

use plantstereo_e2e::{bin, workspace};
use plantstereo_runtime::topics::{Qos, PUBLISHED};

fn read(path: &str) -> String {
    std::fs::read_to_string(workspace().join(path)).unwrap_or_else(|e| panic!("{path}: {e}"))
}

/// The number right before `after` in `text` (e.g. `"0.74"` before `" MB a frame set"`).
fn number_before(text: &str, after: &str) -> String {
    let at = text
        .find(after)
        .unwrap_or_else(|| panic!("README.md no longer says «{after}»"));
    let chars: Vec<char> = text[..at].chars().collect();
    let mut i = chars.len();
    // Digits and points, and a space between digits ("12 000").
    while i > 0 {
        let c = chars[i - 1];
        let inner_space = c == ' '
            && i >= 2
            && i < chars.len()
            && chars[i - 2].is_ascii_digit()
            && chars[i].is_ascii_digit();
        if c.is_ascii_digit() || c == '.' || inner_space {
            i -= 1;
        } else {
            break;
        }
    }
    chars[i..].iter().collect()
}

/// The cells of the row of the first table under `heading` whose first cell starts with `first`.
fn row(doc: &str, heading: &str, first: &str) -> Vec<String> {
    let section = doc
        .split(heading)
        .nth(1)
        .unwrap_or_else(|| panic!("docs/benchmarks.md has no «{heading}»"));
    let line = section
        .lines()
        .take_while(|l| !l.starts_with("## "))
        .find(|l| l.starts_with('|') && l.trim_start_matches('|').trim_start().starts_with(first))
        .unwrap_or_else(|| panic!("docs/benchmarks.md {heading}: no row «{first}»"));
    line.trim_matches('|')
        .split('|')
        .map(|c| c.trim().to_string())
        .collect()
}

#[test]
fn the_readme_is_one_screen_without_issue_numbers() {
    let readme = read("README.md");
    assert!(readme.lines().count() <= 150, "{} lines", readme.lines().count());
    let issue = readme
        .match_indices('#')
        .find(|(i, _)| readme[i + 1..].starts_with(|c: char| c.is_ascii_digit()));
    assert!(
        issue.is_none(),
        "README.md names an issue: {:?}",
        issue.map(|(i, _)| &readme[i..i + 8])
    );
}

#[test]
fn the_readmes_figures_are_the_codes_and_the_benchmarks() {
    let readme = read("README.md");
    // Requirements: the toolchain the workspace declares.
    let cargo = read("Cargo.toml");
    let declared = cargo
        .lines()
        .find_map(|l| l.strip_prefix("rust-version = "))
        .unwrap()
        .trim_matches('"');
    assert!(
        readme.contains(&format!("Rust {declared} or later")),
        "Rust {declared}"
    );
    // The first build: the figure of docs/benchmarks.md's Build section.
    let benchmarks = read("docs/benchmarks.md");
    let minutes = number_before(&readme, " minutes on 2 cores");
    let build = benchmarks.split("## Build").nth(1).expect("a Build section");
    let build = build.split("\n## ").next().unwrap();
    assert!(
        build.contains(&format!("{minutes} minutes")),
        "build time {minutes} min: {build}"
    );

    // Subscribing: our topics' QoS as runtime::topics::PUBLISHED (what the nodes advertise) has it.
    assert!(readme.contains("reliable, volatile, keep last 5 (traits and metrics: 10)"));
    for p in PUBLISHED {
        let depth = if p.topic.ends_with("/traits") || p.topic.ends_with("/eval/metrics") {
            10
        } else {
            5
        };
        match p.qos {
            Qos::Reliable { depth: d } => assert_eq!(d, depth, "{}", p.topic),
            // The latched topics the README names as such.
            Qos::Latched => assert!(
                readme.contains("latched") || p.topic.contains("refined"),
                "{}",
                p.topic
            ),
        }
    }

    // The socket buffer the README has a user set is the one the tests run with.
    let sysctl = "net.core.rmem_max=33554432";
    assert!(readme.contains(sysctl) && read("scripts/test").contains(sysctl));

    // Rerun: the view budget is rerun_node's default, the sizes are the bench's default and --exact rows.
    let help = Command::new(bin("rerun_node")).arg("--help").output().unwrap();
    let help = String::from_utf8_lossy(&help.stdout);
    let points = number_before(&readme, " points:");
    assert!(
        help.contains(&format!("(default {points};")),
        "view points {points}: {help}"
    );
    let default = row(&benchmarks, "## Rerun", "default");
    let exact = row(&benchmarks, "## Rerun", "--exact");
    let said = [
        (number_before(&readme, " MB a frame set, "), &default[1]),
        (number_before(&readme, " MB a minute at 3 Hz"), &default[2]),
        (number_before(&readme, " MB a frame set;"), &exact[1]),
    ];
    for (readme_figure, bench) in said {
        assert_eq!(
            format!("{readme_figure} MB"),
            *bench,
            "README vs docs/benchmarks.md"
        );
    }
}
