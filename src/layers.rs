//! The floors of the crate: which module may use which.
//!
//! A module may use (`crate::...` or `super::...` paths) the modules on its own floor
//! and on the floors below it, never one above. Between modules (rows of [`FLOORS`])
//! the uses must also form no circle, on every floor (`error` prints the numbers of its
//! messages itself, so the range checks of `check` use `error` and not the other way
//! round). Inside each module folder the files must not use each other
//! in a circle either (`super::x` or `crate::<module>::x` between files of one folder; the
//! folder's `mod.rs` is one of its files, a sub-folder counts as one). The unit test of
//! this module reads every file under `src/` and fails naming `file:line` of each use
//! that breaks a rule, so a new import that goes up a floor or closes a circle, or a new
//! module missing from the table, fails `cargo test`.
//!
//! | floor | modules |
//! |---|---|
//! | 0 foundation | `constants`, `error`, `state`, `time`, `scp` (a generic engine), `layers`, `check` (range checks, `finite`/`positive`, the documented `limits`), `files` (atomic writes, data paths) |
//! | 1 physics | `frames`, `bodies`, `elements`, `integrate`, `dynamics`, `data`, `propulsion`, `propagate`, `orbit_measure`, `variational`, `covariance` (6x6 Cholesky and sampling) |
//! | 2 file formats | `formats` (CCSDS OPM, OEM, OCM; thrust history; GMAT script) |
//! | 3 schema | `schema` (the problem file: `Problem`, the core tables, the initial state from an OPM or OEM, and every command's table) |
//! | 4 models | `scenario` (problem to models), `apsides` (where to burn, orbit summaries, impulsive estimates) |
//! | 5 burn design | `targeter` |
//! | 6 end of life | `eol` |
//! | 7 campaign | `campaign` |
//! | 8 studies | `mc`, `optimize` |
//! | 9 reports | `report` (the document model, Markdown and HTML, SVG plots, each command's report) |
//! | 10 commands | `commands` (one thin runner per subcommand, `report_stem`) |
//! | 11 command line | `cli` |
//!
//! What the check reads: paths in code, not in comments (so doc links may point
//! anywhere), and not in a file's `#[cfg(test)] mod` blocks (a unit test may build
//! its inputs with a higher floor); the rest of the file is read to its end. The crate-root re-exports (`ApsisError`, `Result`,
//! `SpacecraftState`) are foundation.

/// Every module of the crate with its floor (see the module docs). A path is placed
/// by the longest row that is a prefix of it (a row may name a sub-module).
pub const FLOORS: &[(&str, u8)] = &[
    ("constants", 0),
    ("error", 0),
    ("state", 0),
    ("time", 0),
    ("scp", 0),
    ("layers", 0),
    ("check", 0),
    ("files", 0),
    ("frames", 1),
    ("bodies", 1),
    ("elements", 1),
    ("integrate", 1),
    ("dynamics", 1),
    ("data", 1),
    ("propulsion", 1),
    ("propagate", 1),
    ("orbit_measure", 1),
    ("variational", 1),
    ("covariance", 1),
    ("formats", 2),
    ("schema", 3),
    ("scenario", 4),
    ("apsides", 4),
    ("targeter", 5),
    ("eol", 6),
    ("campaign", 7),
    ("mc", 8),
    ("optimize", 8),
    ("report", 9),
    ("commands", 10),
    ("cli", 11),
];

/// The row of [`FLOORS`] that places `path` (module segments), if any.
pub fn row_of(path: &[&str]) -> Option<(&'static str, u8)> {
    FLOORS
        .iter()
        .filter(|(row, _)| {
            let row: Vec<&str> = row.split("::").collect();
            row.len() <= path.len() && row[..] == path[..row.len()]
        })
        .max_by_key(|(row, _)| row.split("::").count())
        .copied()
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::collections::{BTreeMap, BTreeSet};
    use std::path::{Path, PathBuf};

    /// One use of a module path: where, and the path's segments.
    struct Use {
        file: String,
        line: usize,
        path: Vec<String>,
    }

    fn rust_files(dir: &Path, out: &mut Vec<PathBuf>) {
        for e in std::fs::read_dir(dir).unwrap() {
            let p = e.unwrap().path();
            if p.is_dir() {
                rust_files(&p, out);
            } else if p.extension().is_some_and(|x| x == "rs") {
                out.push(p);
            }
        }
    }

    /// Module segments of a file under `src/` (`schema/eol.rs` is `schema::eol`,
    /// `target/mod.rs` is `target`); `None` for the crate roots.
    fn module_of(rel: &Path) -> Option<Vec<String>> {
        let mut segs: Vec<String> = rel
            .with_extension("")
            .components()
            .map(|c| c.as_os_str().to_string_lossy().into_owned())
            .collect();
        if segs.last().is_some_and(|s| s == "mod") {
            segs.pop();
        }
        match segs.as_slice() {
            [one] if one == "lib" || one == "main" => None,
            _ => Some(segs),
        }
    }

    /// The `{` and `}` of one line of code outside strings, character literals and a
    /// trailing `//` comment.
    fn code_braces(line: &str) -> (i64, i64) {
        let c: Vec<char> = line.chars().collect();
        let (mut opens, mut closes, mut in_str) = (0, 0, false);
        let mut k = 0;
        while k < c.len() {
            match c[k] {
                '\\' if in_str => k += 1,
                '"' => in_str = !in_str,
                '/' if !in_str && c.get(k + 1) == Some(&'/') => break,
                '\'' if !in_str && c.get(k + 2) == Some(&'\'') => k += 2,
                '{' if !in_str => opens += 1,
                '}' if !in_str => closes += 1,
                _ => {}
            }
            k += 1;
        }
        (opens, closes)
    }

    /// The code of a file without comments and without its `#[cfg(test)] mod` blocks,
    /// wherever they are (a blank line in place of each skipped one, so line numbers
    /// stay), read to the end of the file: code after a test module is checked too.
    fn code_lines(text: &str) -> Vec<String> {
        let lines: Vec<&str> = text.lines().collect();
        let mut kept: Vec<&str> = Vec::with_capacity(lines.len());
        let mut i = 0;
        while i < lines.len() {
            let l = lines[i];
            let next = lines[i + 1..].iter().find(|l| !l.trim().is_empty());
            if l.trim() == "#[cfg(test)]"
                && next.is_some_and(|n| n.trim_start().starts_with("mod "))
            {
                // Skip to the line that closes the module's braces, counting only
                // braces outside strings, character literals and line comments.
                let mut depth = 0i64;
                let mut opened = false;
                while i < lines.len() {
                    let (opens, closes) = code_braces(lines[i]);
                    depth += opens - closes;
                    opened |= opens > 0;
                    kept.push("");
                    i += 1;
                    if opened && depth <= 0 {
                        break;
                    }
                }
                continue;
            }
            kept.push(l);
            i += 1;
        }
        let end = kept.len();
        let lines = kept;
        lines[..end]
            .iter()
            .map(|l| match l.find("//") {
                Some(k) => l[..k].to_string(),
                None => l.to_string(),
            })
            .collect()
    }

    fn ident_end(s: &[u8], mut i: usize) -> usize {
        while i < s.len() && (s[i].is_ascii_alphanumeric() || s[i] == b'_') {
            i += 1;
        }
        i
    }

    /// Module paths named in one line: `crate::a::b`, `super::x`, and the items of a
    /// one-line `crate::{a::b, c}` group. `module` is the file's own module.
    fn paths_in(line: &str, module: &[String]) -> Vec<Vec<String>> {
        let s = line.as_bytes();
        let mut out = Vec::new();
        let mut i = 0;
        while i < s.len() {
            let word_start = i == 0
                || !(s[i - 1].is_ascii_alphanumeric() || s[i - 1] == b'_' || s[i - 1] == b':');
            // Byte-wise: a path starts with ASCII, and `line[i..]` would panic inside a
            // multi-byte character of a string or comment.
            let at = |k: usize, word: &str| s[k..].starts_with(word.as_bytes());
            let (base, rest) = if word_start && at(i, "crate::") {
                (Vec::new(), i + "crate::".len())
            } else if word_start && at(i, "super::") {
                // `super` is the parent of the file's module (of `a/b.rs` and of
                // `a/b/mod.rs` alike, `a`).
                let mut base: Vec<String> = module.to_vec();
                base.pop();
                let mut j = i + "super::".len();
                while at(j, "super::") {
                    base.pop();
                    j += "super::".len();
                }
                (base, j)
            } else {
                i += 1;
                continue;
            };
            let groups: Vec<String> = if s.get(rest) == Some(&b'{') {
                let close = line[rest..].find('}').map_or(line.len(), |k| rest + k);
                line[rest + 1..close]
                    .split(',')
                    .map(|x| x.trim().to_string())
                    .collect()
            } else {
                let mut j = rest;
                loop {
                    let e = ident_end(s, j);
                    if e == j || !line[e..].starts_with("::") {
                        j = e;
                        break;
                    }
                    j = e + 2;
                }
                vec![line[rest..j].to_string()]
            };
            for g in groups {
                let segs: Vec<String> = g
                    .split("::")
                    .map(|x| x.trim().to_string())
                    .take_while(|x| {
                        !x.is_empty() && x.bytes().all(|b| b.is_ascii_alphanumeric() || b == b'_')
                    })
                    .collect();
                // Types and functions start a path's item part: keep module segments.
                let modules: Vec<String> = segs
                    .into_iter()
                    .take_while(|x| x.starts_with(|c: char| c.is_ascii_lowercase()))
                    .collect();
                let mut p = base.clone();
                p.extend(modules);
                out.push(p);
            }
            i = rest;
        }
        out
    }

    fn uses_under(src: &Path) -> Vec<(Vec<String>, Use)> {
        let mut files = Vec::new();
        rust_files(src, &mut files);
        files.sort();
        let mut out = Vec::new();
        for f in files {
            let rel = f.strip_prefix(src).unwrap();
            let Some(module) = module_of(rel) else {
                continue;
            };
            let text = std::fs::read_to_string(&f).unwrap();
            for (k, line) in code_lines(&text).iter().enumerate() {
                for path in paths_in(line, &module) {
                    out.push((
                        module.clone(),
                        Use {
                            file: format!("src/{}", rel.display()),
                            line: k + 1,
                            path,
                        },
                    ));
                }
            }
        }
        out
    }

    fn place(path: &[String]) -> Option<(&'static str, u8)> {
        let p: Vec<&str> = path.iter().map(String::as_str).collect();
        row_of(&p)
    }

    /// The breaks of the two rules among `uses`, each naming `file:line`.
    fn violations(uses: &[(Vec<String>, Use)]) -> Vec<String> {
        let mut errors = Vec::new();
        let mut edges: BTreeMap<&str, BTreeMap<&str, String>> = BTreeMap::new();
        for (module, u) in uses {
            let Some((from, from_floor)) = place(module) else {
                errors.push(format!(
                    "{}: module {} has no row in layers::FLOORS",
                    u.file,
                    module.join("::")
                ));
                continue;
            };
            if u.path.is_empty() {
                continue; // a crate-root item (ApsisError, Result, SpacecraftState)
            }
            let Some((to, to_floor)) = place(&u.path) else {
                errors.push(format!(
                    "{}:{}: crate::{} has no row in layers::FLOORS",
                    u.file,
                    u.line,
                    u.path.join("::")
                ));
                continue;
            };
            if to_floor > from_floor {
                errors.push(format!(
                    "{}:{}: {from} (floor {from_floor}) uses {} (floor {to_floor})",
                    u.file,
                    u.line,
                    u.path.join("::")
                ));
            }
            if from != to {
                edges
                    .entry(from)
                    .or_default()
                    .entry(to)
                    .or_insert_with(|| format!("{}:{}", u.file, u.line));
            }
        }
        let edges: BTreeMap<String, BTreeMap<String, String>> = edges
            .into_iter()
            .map(|(from, out)| {
                let out = out
                    .into_iter()
                    .map(|(to, at)| (to.to_string(), at))
                    .collect();
                (from.to_string(), out)
            })
            .collect();
        errors.extend(circles(&edges));
        errors
    }

    /// The circles of a directed graph (node -> node -> `file:line` of the first use
    /// drawing that edge): a depth-first search reporting the cycle of each back edge
    /// it meets, as `import circle: a -> b (file:line), b -> a (file:line)`.
    fn circles(edges: &BTreeMap<String, BTreeMap<String, String>>) -> Vec<String> {
        fn visit<'a>(
            n: &'a str,
            edges: &'a BTreeMap<String, BTreeMap<String, String>>,
            stack: &mut Vec<&'a str>,
            done: &mut BTreeSet<&'a str>,
            errors: &mut Vec<String>,
        ) {
            if done.contains(n) {
                return;
            }
            if let Some(k) = stack.iter().position(|x| *x == n) {
                let mut cycle: Vec<&str> = stack[k..].to_vec();
                cycle.push(n);
                let at: Vec<String> = cycle
                    .windows(2)
                    .map(|w| format!("{} -> {} ({})", w[0], w[1], edges[w[0]][w[1]]))
                    .collect();
                errors.push(format!("import circle: {}", at.join(", ")));
                return;
            }
            stack.push(n);
            if let Some(out) = edges.get(n) {
                for m in out.keys() {
                    visit(m, edges, stack, done, errors);
                }
            }
            stack.pop();
            done.insert(n);
        }
        let mut errors = Vec::new();
        let mut done = BTreeSet::new();
        for n in edges.keys() {
            visit(n, edges, &mut Vec::new(), &mut done, &mut errors);
        }
        errors
    }

    /// The file-level import graph inside every module folder: for a folder `f`
    /// (a module with files under it), its nodes are `f` itself (its `mod.rs`) and
    /// its direct children `f::x` (a file `x.rs`, or a folder `x/` taken whole). A use
    /// from a file under child `f::a` of a path `f::b::...` draws `f::a -> f::b`; of
    /// a path `f::item` that names no child, `f::a -> f` (an item of `mod.rs`). From
    /// `mod.rs`, a use of `f::b::...` draws `f -> f::b`. `modules` is every file's
    /// module, so a child that uses nothing is still known as a file.
    fn file_edges(
        uses: &[(Vec<String>, Use)],
        modules: &BTreeSet<Vec<String>>,
    ) -> BTreeMap<String, BTreeMap<String, String>> {
        let folders: BTreeSet<&[String]> = modules
            .iter()
            .filter(|m| m.len() > 1)
            .map(|m| &m[..m.len() - 1])
            .collect();
        let mut edges: BTreeMap<String, BTreeMap<String, String>> = BTreeMap::new();
        for (module, u) in uses {
            for f in &folders {
                let n = f.len();
                if module.len() < n
                    || module[..n] != f[..]
                    || u.path.len() < n
                    || u.path[..n] != f[..]
                {
                    continue;
                }
                let child = |p: &[String]| -> String {
                    match p.get(n) {
                        Some(c) if modules.iter().any(|m| m.len() > n && m[..=n] == p[..=n]) => {
                            format!("{}::{c}", f.join("::"))
                        }
                        _ => f.join("::"),
                    }
                };
                let (from, to) = (child(module), child(&u.path));
                if from != to {
                    edges
                        .entry(from)
                        .or_default()
                        .entry(to)
                        .or_insert_with(|| format!("{}:{}", u.file, u.line));
                }
            }
        }
        edges
    }

    /// Every module of a file under `src/` (the crate roots left out).
    fn modules_under(src: &Path) -> BTreeSet<Vec<String>> {
        let mut files = Vec::new();
        rust_files(src, &mut files);
        files
            .iter()
            .filter_map(|f| module_of(f.strip_prefix(src).unwrap()))
            .collect()
    }

    /// Every use goes to the same floor or down, every module has a row, and the
    /// rows use each other in no circle, on any floor.
    #[test]
    fn no_module_uses_a_higher_floor_and_no_circle() {
        let src = Path::new(env!("CARGO_MANIFEST_DIR")).join("src");
        let uses = uses_under(&src);
        assert!(
            uses.len() > 500,
            "the scan found only {} uses: is it reading src/?",
            uses.len()
        );
        let mut errors = violations(&uses);
        errors.extend(circles(&file_edges(&uses, &modules_under(&src))));
        assert!(
            errors.is_empty(),
            "layering broken ({}):\n{}",
            errors.len(),
            errors.join("\n")
        );
    }

    /// The check can fail: paths are read as the compiler resolves them, and a use of a
    /// higher floor, a circle and a module without a row are each reported.
    #[test]
    fn the_check_finds_an_upward_use_and_a_circle() {
        let line = "use crate::campaign::evaluate; let x = super::apsis::next_apsis; use crate::{eol::deorbit, check::Limits};";
        let module: Vec<String> = ["eol"].iter().map(|s| s.to_string()).collect();
        let got = paths_in(line, &module);
        let got: Vec<String> = got.iter().map(|p| p.join("::")).collect();
        assert_eq!(
            got,
            [
                "campaign::evaluate",
                "apsis::next_apsis",
                "eol::deorbit",
                "check"
            ]
        );
        let nested: Vec<String> = ["schema", "eol"].iter().map(|s| s.to_string()).collect();
        let got = paths_in("use super::campaign::ApsisDefinition;", &nested);
        assert_eq!(got[0].join("::"), "schema::campaign");
        let corrector: Vec<String> = vec!["targeter".into(), "corrector".into()];
        let got = paths_in(
            "use super::super::eol::X; use super::TargetIteration;",
            &corrector,
        );
        assert_eq!(got[0].join("::"), "eol");
        assert_eq!(got[1].join("::"), "targeter");
        let place_str = |p: &str| row_of(&p.split("::").collect::<Vec<_>>());
        assert_eq!(place_str("campaign").unwrap().1, 7);
        assert!(place_str("eol").unwrap().1 < place_str("campaign").unwrap().1);
        assert_eq!(place_str("check::Limits").unwrap().1, 0);
        assert_eq!(place_str("formats::oem").unwrap().1, 2);
        assert_eq!(place_str("schema::optimizer").unwrap().1, 3);
        assert!(place_str("report::plot").unwrap().1 > place_str("optimize").unwrap().1);
        assert!(place_str("nowhere").is_none());
        let code = code_lines("use crate::a; // crate::b\n/// [`crate::c`]\n#[cfg(test)]\nmod tests {\n use crate::d;\n}\nuse crate::e;\n");
        let all: Vec<String> = code
            .iter()
            .flat_map(|l| paths_in(l, &module))
            .map(|p| p.join("::"))
            .collect();
        // The test module is skipped, and the code after it is read.
        assert_eq!(all, ["a", "e"]);
        assert_eq!(code.len(), 7);
        // The old circle: eol used campaign, which uses eol; and a module with no row.
        let u = synthetic_use;
        let found = violations(&[
            u("eol", "campaign", 43),
            u("campaign", "eol", 42),
            u("campaign", "targeter", 53),
            u("nowhere", "time", 1),
        ]);
        assert_eq!(found.len(), 3, "{found:?}");
        assert_eq!(
            found[0],
            "src/eol.rs:43: eol (floor 6) uses campaign (floor 7)"
        );
        assert!(found[1].contains("no row"), "{found:?}");
        assert_eq!(
            found[2],
            "import circle: campaign -> eol (src/campaign.rs:42), eol -> campaign (src/eol.rs:43)"
        );
        assert!(violations(&[u("campaign", "eol", 42), u("eol", "targeter", 1)]).is_empty());
    }

    /// A use by module `m` (in `src/m.rs`) at `line` of the path `p`, for the self-tests.
    fn synthetic_use(m: &str, p: &str, line: usize) -> (Vec<String>, Use) {
        (
            m.split("::").map(str::to_string).collect(),
            Use {
                file: format!("src/{}.rs", m.replace("::", "/")),
                line,
                path: p.split("::").map(str::to_string).collect(),
            },
        )
    }

    /// The file-level check can fail: a circle between two files of one folder, and
    /// one through the folder's `mod.rs`, are each reported with `file:line`.
    #[test]
    fn the_check_finds_a_circle_between_files() {
        let u = synthetic_use;
        // A circle between two files of one folder, which the rows do not see: the
        // optimizer's problem records used the re-flight, which uses the records.
        let modules: BTreeSet<Vec<String>> = [
            "optimize",
            "optimize::problem",
            "optimize::verify",
            "optimize::plan",
        ]
        .iter()
        .map(|m| m.split("::").map(str::to_string).collect())
        .collect();
        let two = [
            u("optimize::problem", "optimize::verify", 12),
            u("optimize::verify", "optimize::problem", 109),
            u("optimize::verify", "optimize::plan", 108),
            u("optimize::verify", "schema", 3),
        ];
        assert!(
            violations(&two).is_empty(),
            "one row: no circle between modules"
        );
        let found = circles(&file_edges(&two, &modules));
        assert_eq!(
            found,
            ["import circle: optimize::problem -> optimize::verify (src/optimize/problem.rs:12), optimize::verify -> optimize::problem (src/optimize/verify.rs:109)"]
        );
        // A use of an item of `mod.rs` is an edge to the folder's own file.
        let through_mod = [
            u("optimize", "optimize::plan", 5),
            u("optimize::plan", "optimize::Outcome", 7),
        ];
        let found = circles(&file_edges(&through_mod, &modules));
        assert_eq!(
            found,
            ["import circle: optimize -> optimize::plan (src/optimize.rs:5), optimize::plan -> optimize (src/optimize/plan.rs:7)"]
        );
        // A chain of files is no circle.
        let chain = [
            u("optimize::verify", "optimize::problem", 109),
            u("optimize::problem", "optimize::plan", 1),
        ];
        assert!(circles(&file_edges(&chain, &modules)).is_empty());
    }
}
