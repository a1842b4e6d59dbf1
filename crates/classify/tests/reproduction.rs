//! `REPRODUCTION.md` against the committed results and against the paper:
//! every label, σ* and figure number in its tables must be what the named
//! results hold, every verdict must follow from the paper's value, the
//! tolerance and ours, and the "where we differ" list is generated from the
//! verdicts (`REPRODUCTION_UPDATE=1 cargo test -p epimorph-classify --test
//! reproduction` rewrites it).

#[path = "reproduction/claims.rs"]
mod claims;
#[path = "reproduction/excerpts.rs"]
mod excerpts;
#[path = "reproduction/fig5a.rs"]
mod fig5a;
#[path = "reproduction/phase.rs"]
mod phase;
#[path = "reproduction/tolerance.rs"]
mod tolerance;

use std::collections::HashMap;
use std::path::{Path, PathBuf};

use claims::{Table, parse_paper, quoted, table, verdict, written};
use epimorph_classify::diagram::read_table;

fn repo() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

fn reproduction() -> String {
    std::fs::read_to_string(repo().join("REPRODUCTION.md")).unwrap()
}

const MORPHOLOGY: &str = "| id | claim | paper says (where) | strain |";
const FIGURES: &str = "| id | claim | paper says (where) | paper | tolerance (why) |";
const SIGMA_STAR: &str = "| id | α+β |";
const LAW: &str = "| id | law |";
const PATCH: &str = "| id | patch |";
const CONCLUSIONS: &str = "| ids | conclusion |";
const DEFINITIONS: &str = "| definition | candidates (rows) | verdicts |";
const FIG5A: &str =
    "| id | claim | strain | σ | β−α | paper | ours | confidence | phase | verdict |";
const FIG5A_BEGIN: &str =
    "<!-- fig5a points: generated from results/fig5a by crates/classify/tests/reproduction.rs -->";
const FIG5A_END: &str = "<!-- end of the fig5a points -->";

fn same_number(a: &str, b: &str) -> bool {
    matches!((a.parse::<f64>(), b.parse::<f64>()), (Ok(x), Ok(y)) if x == y)
}

/// `ours` is a label that every done run of the row's grid point carries, or
/// `label (k of n)`: k of its n done runs carry it; the replicas column ends
/// with n, the number of done runs. The verdict: `agrees` where every run
/// carries the paper's label, `split` where some do, `differs` where none
/// does, `no number in the paper` where the paper names none (`—`). At
/// β−α = 0 a run labelled the mirror of the paper's label (precrypts for
/// previlli) carries it.
#[test]
fn the_morphology_table_matches_the_committed_summaries() {
    let rows = table(&reproduction(), MORPHOLOGY).rows;
    assert!(rows.len() >= 9);
    for row in rows {
        let [strain, sigma, db, ours, patch, results] =
            ["strain", "σ", "β−α", "ours", "patch, replicas", "results"].map(|k| &row[k]);
        let summary = read_table(&repo().join(results).join("summary.csv"), &["label"]).unwrap();
        let labels: Vec<&str> = summary
            .iter()
            .filter(|r| {
                r["strain_mode"] == *strain
                    && same_number(&r["sigma"], sigma)
                    && same_number(&r["beta_minus_alpha"], db)
                    && r["status"] == "done"
            })
            .map(|r| r["label"].as_str())
            .collect();
        let what = format!("{} ({results}: {strain} σ = {sigma} β−α = {db})", row["id"]);
        assert!(!labels.is_empty(), "{what}: no done run");
        let (label, k) = match ours.split_once(" (") {
            Some((label, count)) => {
                let (k, n) = count
                    .trim_end_matches(')')
                    .split_once(" of ")
                    .unwrap_or_else(|| panic!("{what}: `{ours}` is not `label (k of n)`"));
                assert_eq!(n.parse::<usize>().unwrap(), labels.len(), "{what}: runs");
                (label, k.parse::<usize>().unwrap())
            }
            None => (ours.as_str(), labels.len()),
        };
        let carrying = labels.iter().filter(|l| **l == label).count();
        assert_eq!(
            carrying, k,
            "{what}: runs labelled {label} among {labels:?}"
        );
        let replicas = patch.rsplit(", ").next().unwrap();
        assert_eq!(
            replicas.parse::<usize>().ok(),
            Some(labels.len()),
            "{what}: `{patch}`"
        );
        assert_eq!(
            row["verdict"],
            label_verdict(&row, &labels),
            "{what}: ours {labels:?}"
        );
    }
}

/// The verdict of a morphology row from its runs' labels.
fn label_verdict(row: &HashMap<String, String>, labels: &[&str]) -> &'static str {
    let paper = row["paper"].split(" (derived: ").next().unwrap();
    if paper == "—" {
        return claims::NO_NUMBER;
    }
    let quote = &row["paper says (where)"];
    let words: &[&str] = match paper {
        "previlli" => &["previll", "protovilli"],
        "villi" => &["villi", "villus"],
        other => &[other],
    };
    assert!(
        row["paper"].contains("(derived: ") || words.iter().any(|w| quote.contains(w)),
        "{}: the label `{paper}` is neither in the quote nor marked derived",
        row["id"]
    );
    // At β−α = 0 the model is its own mirror image, so bumps and pits are
    // previlli or, equivalently, precrypts (§3), and villi crypts.
    let balanced = same_number(&row["β−α"], "0");
    let mirror = match paper {
        "previlli" => "precrypts",
        "villi" => "crypts",
        other => other,
    };
    let carries = |l: &str| l == paper || (balanced && l == mirror);
    match labels.iter().filter(|l| carries(l)).count() {
        k if k == labels.len() => claims::AGREES,
        0 => claims::DIFFERS,
        _ => "split",
    }
}

/// Checks a σ* row (`ours` as `σ* [low, high]`, `bracket` as `solid, fluid`)
/// against `results/sigma_star.csv`.
fn check_sigma_star_row(apb: &str, ours: &str, bracket: &str, results: &str) {
    let stars = read_table(
        &repo().join(results).join("sigma_star.csv"),
        &["sigma_star", "last_solid", "first_fluid"],
    )
    .unwrap();
    let r = stars
        .iter()
        .find(|r| same_number(&r["alpha_plus_beta"], apb))
        .unwrap_or_else(|| panic!("{results}: no α+β = {apb}"));
    for (shown, column) in written(ours)
        .iter()
        .zip(["sigma_star", "ci_low", "ci_high"])
    {
        let value: f64 = r[column].parse().unwrap();
        assert_eq!(
            format!("{value:.3}"),
            *shown,
            "{results}: α+β = {apb}, {column}"
        );
    }
    for (shown, column) in written(bracket).iter().zip(["last_solid", "first_fluid"]) {
        assert!(
            same_number(&r[column], shown),
            "{results}: α+β = {apb}, {column}"
        );
    }
}

#[test]
fn the_sigma_star_tables_match_the_committed_analysis() {
    let text = reproduction();
    let rows = table(&text, SIGMA_STAR).rows;
    assert_eq!(rows.len(), 5);
    for r in &rows {
        check_sigma_star_row(
            &r["α+β"],
            &r["ours σ* [95 % CI]"],
            &r["last solid, first fluid σ"],
            &r["results"],
        );
    }
    // The finite-size and step checks: the same α+β on other patches and steps.
    for r in table(&text, PATCH).rows {
        check_sigma_star_row(
            &r["α+β"],
            &r["ours σ* [95 % CI]"],
            &r["last solid, first fluid σ"],
            &r["results"],
        );
    }
    // The law σ* = A (α+β)^b against fit.json.
    let fits = table(&text, LAW).rows;
    assert_eq!(fits.len(), 3);
    for r in fits {
        let (quantity, results) = (&r["law"], &r["results"]);
        let fit: serde_json::Value = serde_json::from_str(
            &std::fs::read_to_string(repo().join(results).join("fit.json")).unwrap(),
        )
        .unwrap();
        let law = &fit["law"];
        let (value, ci) = match quantity.as_str() {
            "A" => ("prefactor", "prefactor_ci"),
            "b" => ("exponent", "exponent_ci"),
            "σ*(2)" => ("sigma_star_at_2", "sigma_star_at_2_ci"),
            other => panic!("unknown law row {other}"),
        };
        let expected = [
            law[value].as_f64().unwrap(),
            law[ci][0].as_f64().unwrap(),
            law[ci][1].as_f64().unwrap(),
        ];
        for (shown, v) in written(&r["ours [95 % CI]"]).iter().zip(expected) {
            assert_eq!(format!("{v:.3}"), *shown, "{results}: {quantity}");
        }
    }
}

/// Every number of the figure table: the `ours` cell's numbers, in order,
/// are the named columns (`a, b`) of the row of `file` whose `key = value`
/// pairs (`k1 = v1; k2 = v2`) match, printed at the cell's precision.
#[test]
fn the_figure_table_matches_the_committed_analyses() {
    let rows = table(&reproduction(), FIGURES).rows;
    assert!(!rows.is_empty(), "no figure rows");
    for row in rows {
        let [id, ours, file, key, columns] =
            ["id", "ours", "file", "key", "columns"].map(|k| &row[k]);
        let columns: Vec<&str> = columns.split(',').map(str::trim).collect();
        let data = read_table(&repo().join(file), &columns).unwrap();
        let keys: Vec<(&str, &str)> = key
            .split(';')
            .map(|kv| {
                let (k, v) = kv.split_once('=').expect("key = value");
                (k.trim(), v.trim())
            })
            .collect();
        let r = data
            .iter()
            .find(|r| {
                keys.iter()
                    .all(|(k, v)| same_number(&r[*k], v) || r[*k] == *v)
            })
            .unwrap_or_else(|| panic!("{file}: no row {key} ({id})"));
        let shown = written(ours);
        assert!(
            shown.len() >= columns.len(),
            "{id}: `{ours}` shows fewer numbers than {columns:?}"
        );
        for (s, c) in shown.iter().zip(&columns) {
            let decimals = s.split_once('.').map_or(0, |(_, d)| d.len());
            let value: f64 = r[*c].parse().unwrap();
            assert_eq!(
                format!("{value:.decimals$}"),
                *s,
                "{file}: {c} of {key} ({id})"
            );
        }
    }
}

/// The numeric tables' rows (figures, σ*, the law, the patch checks), each
/// with its id, quote, paper, tolerance, ours and verdict cells.
fn numeric_rows(text: &str) -> Vec<HashMap<String, String>> {
    let rename = |mut r: HashMap<String, String>, from: &[&str]| {
        for (to, from) in ["paper", "ours"].iter().zip(from) {
            let v = r
                .remove(*from)
                .unwrap_or_else(|| panic!("no column {from}"));
            r.insert(to.to_string(), v);
        }
        r
    };
    let mut rows = table(text, FIGURES).rows;
    for (header, paper, ours) in [
        (SIGMA_STAR, "paper σ*", "ours σ* [95 % CI]"),
        (LAW, "paper", "ours [95 % CI]"),
        (PATCH, "paper σ*", "ours σ* [95 % CI]"),
    ] {
        rows.extend(
            table(text, header)
                .rows
                .into_iter()
                .map(|r| rename(r, &[paper, ours])),
        );
    }
    rows
}

/// Every verdict of the numeric tables follows from the paper's value, the
/// tolerance and ours; a value the paper states is in its quote, one that is
/// not is marked derived; every tolerance says why.
#[test]
fn every_verdict_follows_from_the_numbers() {
    let text = reproduction();
    let rows = numeric_rows(&text);
    let mut first: HashMap<String, claims::Measured> = HashMap::new();
    for r in &rows {
        let value = claims::measured(&r["ours"]).unwrap_or(claims::Measured {
            value: f64::NAN,
            se: None,
            interval: None,
        });
        let id = r["id"].clone();
        assert!(first.insert(id.clone(), value).is_none(), "id {id} twice");
    }
    let mut judged = [0usize; 4];
    for r in &rows {
        let id = &r["id"];
        let paper = parse_paper(&r["paper"]).unwrap_or_else(|e| panic!("{id}: {e}"));
        let tolerance =
            tolerance::parse(&r["tolerance (why)"]).unwrap_or_else(|e| panic!("{id}: {e}"));
        let quote = &r["paper says (where)"];
        assert!(
            quote.contains('§') || quote.contains("Fig."),
            "{id}: the quote names no section or figure"
        );
        for c in &paper.conditions {
            if let claims::Condition::Value(x) = c {
                assert!(
                    paper.derived || quoted(*x, quote),
                    "{id}: {x} is not in the quote `{quote}`, nor marked derived"
                );
            }
        }
        for c in &paper.conditions {
            if let (claims::Condition::Value(x), Some(t)) = (c, &tolerance) {
                t.check((*x, paper.derived), &first[id], &first)
                    .unwrap_or_else(|e| panic!("{id}: {e}"));
            }
        }
        let tolerance = tolerance.map(|t| t.half_width);
        let expected =
            verdict(&paper, tolerance, &r["ours"], &first).unwrap_or_else(|e| panic!("{id}: {e}"));
        assert_eq!(
            r["verdict"], expected,
            "{id}: paper {}, ours {}",
            r["paper"], r["ours"]
        );
        judged[[
            claims::AGREES,
            claims::DIFFERS,
            claims::NO_NUMBER,
            claims::WITHIN_NOISE,
        ]
        .iter()
        .position(|v| *v == expected)
        .unwrap()] += 1;
    }
    assert!(
        judged.iter().all(|n| *n > 0),
        "agrees, differs, no number, within noise: {judged:?}"
    );
}

const BEGIN: &str = "<!-- where we differ: generated from the verdicts and the conclusions table by crates/classify/tests/reproduction.rs -->";
const END: &str = "<!-- end of the generated list -->";

/// The "where we differ" list: per conclusion, the claim of its first row,
/// what the conclusion is, and the rows it covers with their paper and ours
/// (what was measured stays in the conclusions table).
fn differences(text: &str) -> String {
    let mut verdicts: Vec<HashMap<String, String>> = table(text, MORPHOLOGY).rows;
    verdicts.extend(table(text, FIG5A).rows);
    verdicts.extend(table(text, phase::HEADER).rows);
    verdicts.extend(numeric_rows(text));
    let differing: Vec<&HashMap<String, String>> = verdicts
        .iter()
        .filter(|r| ["differs", "split"].contains(&r["verdict"].as_str()))
        .collect();
    let Table { rows: conclusions } = table(text, CONCLUSIONS);
    let mut covered: HashMap<&str, usize> = HashMap::new();
    let mut out = String::new();
    for c in &conclusions {
        let kind = c["conclusion"].as_str();
        assert!(
            ["explained", "fixed", "real difference"].contains(&kind),
            "conclusion `{kind}`: explained, fixed or real difference"
        );
        let ids: Vec<&str> = c["ids"].split(',').map(str::trim).collect();
        let mut shown = Vec::new();
        for id in &ids {
            let r = differing
                .iter()
                .find(|r| r["id"] == *id)
                .unwrap_or_else(|| panic!("conclusion for `{id}`, which is not a differing row"));
            *covered.entry(r["id"].as_str()).or_default() += 1;
            shown.push(format!("`{id}` (paper {}; ours {})", r["paper"], r["ours"]));
        }
        assert!(
            c["what was measured"].len() > 40,
            "the conclusion for {ids:?} says nothing of what was measured"
        );
        let first = differing.iter().find(|r| r["id"] == ids[0]).unwrap();
        out.push_str(&format!(
            "- {}, **{kind}**: {}.\n",
            first["claim"],
            shown.join(", ")
        ));
    }
    for r in &differing {
        assert_eq!(
            covered.get(r["id"].as_str()),
            Some(&1),
            "the differing row `{}` needs exactly one conclusion",
            r["id"]
        );
    }
    out
}

/// The list between the markers is what the verdicts give; with
/// `REPRODUCTION_UPDATE=1` it is rewritten instead.
#[test]
fn the_list_of_differences_is_generated_from_the_verdicts() {
    let expected = format!("\n{}", differences(&reproduction()));
    generated((BEGIN, END), &expected, "list of differences");
}

/// The generated block of REPRODUCTION.md between `markers` checked against
/// `expected`; with `REPRODUCTION_UPDATE=1` rewritten instead (atomically,
/// the file read again under [`rewrite`]'s lock so that blocks rewritten side
/// by side keep each other's).
fn generated((begin, end): (&str, &str), expected: &str, what: &str) {
    let text = reproduction();
    let (_, rest) = text
        .split_once(begin)
        .unwrap_or_else(|| panic!("the {what}'s begin marker"));
    let (block, _) = rest
        .split_once(end)
        .unwrap_or_else(|| panic!("the {what}'s end marker"));
    if std::env::var_os("REPRODUCTION_UPDATE").is_some() {
        rewrite(|text| {
            let (before, rest) = text.split_once(begin).expect("the block's begin marker");
            let (_, after) = rest.split_once(end).expect("the block's end marker");
            format!("{before}{begin}{expected}{end}{after}")
        });
    } else {
        assert_eq!(
            block, expected,
            "REPRODUCTION.md's {what} is stale: REPRODUCTION_UPDATE=1 cargo test -p epimorph-classify --test reproduction"
        );
    }
}

/// Rewrites REPRODUCTION.md as `change` makes it, one test at a time.
fn rewrite(change: impl FnOnce(&str) -> String) {
    static LOCK: std::sync::Mutex<()> = std::sync::Mutex::new(());
    let _held = LOCK.lock().unwrap_or_else(|e| e.into_inner());
    let path = repo().join("REPRODUCTION.md");
    let tmp = path.with_extension("md.tmp");
    std::fs::write(&tmp, change(&reproduction())).unwrap();
    std::fs::rename(tmp, path).unwrap();
}

/// Every results file or folder that `REPRODUCTION.md` names (pictures
/// included) is in the repository; names with a placeholder (`<run>`, `*`)
/// are left out.
#[test]
fn every_results_path_the_table_names_exists() {
    let text = reproduction();
    let mut checked = 0;
    for (path, placeholder) in results_paths(&text) {
        if placeholder {
            continue;
        }
        assert!(
            repo().join(path).exists(),
            "REPRODUCTION.md names `{path}`, which is not in the repository"
        );
        checked += 1;
    }
    assert!(checked > 50, "only {checked} results paths found");
}

/// Every `results/…` path `text` names, and whether a placeholder (`<run>`,
/// `*`, `{…}`) follows where the path stops.
fn results_paths(text: &str) -> impl Iterator<Item = (&str, bool)> {
    let allowed = |c: char| c.is_ascii_alphanumeric() || "_./-".contains(c);
    text.match_indices("results/").map(move |(at, _)| {
        let rest = &text[at..];
        let end = rest.find(|c: char| !allowed(c)).unwrap_or(rest.len());
        (
            rest[..end].trim_end_matches('.'),
            rest[end..].starts_with(['<', '*', '{']),
        )
    })
}

#[path = "reproduction/sections.rs"]
mod sections;

/// Every section REPRODUCTION.md cites is one the paper prints (no `§3b`),
/// and, where the paper's source is beside the checkout, every quote it
/// cites a section for is in that section.
#[test]
fn every_section_cited_is_printed_and_holds_its_quote() {
    let text = reproduction();
    let cited = sections::citations(&text);
    assert!(cited.len() > 50, "{} citations", cited.len());
    for (number, cell) in &cited {
        assert!(
            sections::PRINTED.contains(&number.as_str()),
            "§{number} (…{cell}) is no section the paper prints: {:?}",
            sections::PRINTED
        );
    }
    let Some(tex) = sections::source() else {
        eprintln!("the paper's source is not beside the checkout: its quotes are not looked up");
        return;
    };
    let printed = sections::sections(&tex);
    let numbers: Vec<&str> = printed.iter().map(|(n, _)| n.as_str()).collect();
    assert_eq!(
        numbers,
        sections::PRINTED,
        "the source's sections as printed"
    );
    let mut looked = 0;
    for (number, cell) in &cited {
        let Some(fragments) = sections::quote(cell) else {
            continue;
        };
        let body = &printed.iter().find(|(n, _)| n == number).unwrap().1;
        for f in &fragments {
            assert!(
                body.contains(f.as_str()),
                "§{number}: \"{f}\" is not in that section"
            );
        }
        looked += 1;
    }
    assert!(looked > 40, "{looked} quotes looked up");
}

/// The check finds a quote cited at the wrong section, and a section the
/// paper does not print.
#[test]
fn a_quote_at_the_wrong_section_is_found() {
    let cells = sections::citations("| §3: \"this buckling time is slightly shorter\" | §3b |");
    assert_eq!(cells[0].0, "3");
    assert_eq!(cells[1].0, "3b");
    assert!(!sections::PRINTED.contains(&cells[1].0.as_str()));
    let q = sections::quote(&cells[0].1).unwrap();
    assert_eq!(
        q,
        vec!["this buckling time is slightly shorter".to_string()]
    );
    if let Some(tex) = sections::source() {
        let printed = sections::sections(&tex);
        let body = |n: &str| &printed.iter().find(|(m, _)| m == n).unwrap().1;
        assert!(body("3.1").contains(&q[0]));
        assert!(!body("4").contains(&q[0]), "not in the discussion");
    }
}

/// The `fig5a` text diagram in the README is the one its committed summary
/// draws.
#[test]
fn the_readme_diagram_is_the_committed_fig5a() {
    use epimorph_classify::diagram::{aggregate, diagram_text};
    let path = repo().join("results/fig5a/summary.csv");
    let rows = epimorph_classify::store::summary::read(&path).unwrap();
    let text = diagram_text(&aggregate(&path, &rows).unwrap());
    let grid = text.split("\n\n*").next().unwrap().trim_end();
    let readme = std::fs::read_to_string(repo().join("README.md")).unwrap();
    assert!(
        readme.contains(&format!("```\n{grid}\n```")),
        "README's fig5a diagram is stale; `classify diagram results/fig5a` draws\n{grid}"
    );
}

/// Every point of the committed Fig. 5a is a row, with the paper's label by
/// the reading of §4 (`fig5a::paper_label`), ours, its confidences and
/// phases, and the verdict; the counts above the table are the verdicts'.
/// With `REPRODUCTION_UPDATE=1` the block is rewritten instead.
#[test]
fn every_fig5a_point_is_a_row_of_the_committed_diagram() {
    let rows = read_table(&repo().join("results/fig5a/summary.csv"), &["label"]).unwrap();
    let verdict = |paper: &str, db: &str, labels: &[&str]| {
        let row: HashMap<String, String> = [
            ("id", "5a".to_string()),
            ("paper", format!("{paper} (derived: §4 on Fig. 5a)")),
            ("paper says (where)", String::new()),
            ("β−α", db.to_string()),
        ]
        .into_iter()
        .map(|(k, v)| (k.to_string(), v))
        .collect();
        label_verdict(&row, labels)
    };
    let expected = fig5a::block(&rows, verdict);
    assert_eq!(expected.matches("| 5a-").count(), 84, "{expected}");
    generated((FIG5A_BEGIN, FIG5A_END), &expected, "Fig. 5a points");
}

/// Every definition chosen after the comparison lists its candidates' rows
/// with the verdict under each: each verdict is its row's, every candidate
/// after the first says in its claim that it was chosen after, and every row
/// that says so is a candidate of a listed definition.
#[test]
fn each_definition_chosen_after_the_comparison_shows_every_candidates_verdict() {
    let text = reproduction();
    let rows = numeric_rows(&text);
    let verdict_of = |id: &str| {
        rows.iter()
            .find(|r| r["id"] == id)
            .unwrap_or_else(|| panic!("no row `{id}`"))
    };
    let definitions = table(&text, DEFINITIONS).rows;
    assert!(!definitions.is_empty());
    let mut listed = Vec::new();
    for d in &definitions {
        let candidates: Vec<&str> = d["candidates (rows)"].split("; ").collect();
        let verdicts: Vec<&str> = d["verdicts"].split("; ").collect();
        assert_eq!(candidates.len(), verdicts.len(), "{}", d["definition"]);
        for (k, (candidate, verdicts)) in candidates.iter().zip(&verdicts).enumerate() {
            let (_, ids) = candidate
                .rsplit_once(": ")
                .unwrap_or_else(|| panic!("`{candidate}`: `what: id, …` expected"));
            let ids: Vec<&str> = ids.split(", ").collect();
            let verdicts: Vec<&str> = verdicts.split(", ").collect();
            assert_eq!(ids.len(), verdicts.len(), "{candidate}");
            for (id, v) in ids.iter().zip(&verdicts) {
                let row = verdict_of(id);
                assert_eq!(row["verdict"], *v, "{id} in `{}`", d["definition"]);
                let marked = row["claim"].contains("(chosen after the comparison)");
                assert!(
                    k == 0 || marked,
                    "{id}: a later candidate says it was chosen after"
                );
                listed.push(id.to_string());
            }
        }
    }
    for r in &rows {
        let claim = r.get("claim").map_or("", String::as_str);
        if claim.contains("(chosen after the comparison)") {
            assert!(
                listed.contains(&r["id"]),
                "{}: chosen after the comparison, but no definition lists it",
                r["id"]
            );
        }
    }
}
