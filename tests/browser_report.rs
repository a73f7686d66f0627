//! The HTML review report is a web page, so it is tested in a real browser (issue 13):
//! headless Chromium renders `evaluate-report.html` of a fresh run, and the test checks
//! that nothing was logged to the console and that the plot and the tables are there
//! and laid out (non-zero size, drawn shapes, table rows).
//!
//! A reviewer must be able to read it (issue 28 item 8), so the browser also fails a
//! report on what it renders, not on what the HTML says: any text outside code that
//! is still Markdown syntax (`**`, backticks, backslash escapes, `](`, `# `, `|---`),
//! any element that reaches outside the page's column (unless a scrolling box clips
//! it) or makes the page scroll sideways, a number in a table cell that is not
//! right-aligned, a date broken over two lines, and a report without its summary box
//! first. These run on fresh `evaluate` and `propagate` reports and on the committed
//! reports of the other commands under `results/`; `APSIS_REPORT_UNDER_TEST=FILE`
//! with `--ignored` runs them on any report (e.g. one written by an older apsis).
//!
//! Chromium is found as `$APSIS_CHROMIUM`, else `chromium`, `chromium-browser`,
//! `google-chrome` or `google-chrome-stable` on `PATH` (Debian: `apt-get install -y
//! chromium`; `.ci/run` installs it). Without a browser the test is skipped with a
//! message on a developer's machine, and fails in CI (`CI` set): CI must run it.

mod common;

use std::path::{Path, PathBuf};
use std::process::Command;

use common::{apsis, problem, stderr};

fn find_chromium() -> Option<PathBuf> {
    if let Some(p) = std::env::var_os("APSIS_CHROMIUM") {
        return Some(PathBuf::from(p));
    }
    let path = std::env::var_os("PATH")?;
    [
        "chromium",
        "chromium-browser",
        "google-chrome",
        "google-chrome-stable",
    ]
    .iter()
    .flat_map(|name| std::env::split_paths(&path).map(move |dir| dir.join(name)))
    .find(|p| p.is_file())
}

/// A page that loads each report of `REPORTS` in turn in a frame 1000 px wide and
/// writes what it finds as JSON into `<pre id="result">` (file URLs; with
/// `--allow-file-access-from-files` the page may look inside the frame).
const PROBE: &str = r#"<!DOCTYPE html><html><head><meta charset="utf-8"></head><body>
<pre id="result">not loaded</pre>
<iframe id="f" width="1000" height="900"></iframe>
<script>
var REPORTS = @REPORTS@;
var results = [];
var MARKDOWN = [/\*\*/, /`/, /\\[!-\/:-@\[-`{-~]/, /\]\(/, /(^|\s)\*[^\s*][^*]*\*($|[\s.,:;)])/,
                /(^|\s)_[^\s_][^_]*_($|[\s.,:;)])/, /^\s*#{1,6}\s/, /\|\s*:?-{3,}/];
var NUMBER = /^[+\-\u2212]?\d[\d.]*(e[+\-]?\d+)?( \[[^\]]*\])?$/;
var DATE = /\d{4}-\d\d-\d\dT\d\d:\d\d(:\d\d(\.\d+)?)?/;
function texts(d, skip) {
  var w = d.createTreeWalker(d.body, NodeFilter.SHOW_TEXT), out = [], n;
  while ((n = w.nextNode())) {
    if (!n.parentElement.closest(skip) && n.textContent.trim()) out.push(n);
  }
  return out;
}
function readability(d, win) {
  var f = { markdown: [], overwide: [], left_numbers: [], wrapped_dates: [] };
  var body = d.body, bs = win.getComputedStyle(body), br = body.getBoundingClientRect();
  var left = br.left + parseFloat(bs.paddingLeft), right = br.right - parseFloat(bs.paddingRight);
  texts(d, 'pre, code, svg, style, script').forEach(function (n) {
    var t = n.textContent;
    if (MARKDOWN.some(function (re) { return re.test(t); })) f.markdown.push(t.trim().slice(0, 100));
  });
  Array.from(d.querySelectorAll('body *')).forEach(function (e) {
    if (e.closest('svg') && e.tagName.toLowerCase() !== 'svg') return;
    for (var a = e.parentElement; a && a !== body; a = a.parentElement) {
      var ox = win.getComputedStyle(a).overflowX;
      if (ox === 'auto' || ox === 'scroll' || ox === 'hidden') return;
    }
    var r = e.getBoundingClientRect();
    if (r.width > 0 && (r.right > right + 1 || r.left < left - 1)) {
      f.overwide.push(e.tagName.toLowerCase() + ' ' + Math.round(r.left) + '..' + Math.round(r.right) +
        ' px (column ' + Math.round(left) + '..' + Math.round(right) + '): ' +
        (e.textContent || '').trim().slice(0, 50));
    }
  });
  var de = d.documentElement;
  if (de.scrollWidth > de.clientWidth + 1) f.overwide.push('the page scrolls sideways: ' + de.scrollWidth + ' > ' + de.clientWidth + ' px');
  Array.from(d.querySelectorAll('td')).forEach(function (c) {
    var t = c.textContent.trim(), a = win.getComputedStyle(c).textAlign;
    if (NUMBER.test(t) && a !== 'right' && a !== 'end') f.left_numbers.push(t);
  });
  texts(d, 'pre, svg').forEach(function (n) {
    var m = DATE.exec(n.textContent);
    if (!m) return;
    var rg = d.createRange();
    rg.setStart(n, m.index);
    rg.setEnd(n, m.index + m[0].length);
    var tops = new Set(Array.from(rg.getClientRects()).filter(function (r) { return r.width > 0; })
      .map(function (r) { return Math.round(r.top); }));
    if (tops.size > 1) f.wrapped_dates.push(m[0]);
  });
  var h1 = d.querySelector('h1'), next = h1 && h1.nextElementSibling;
  f.summary = next && next.classList.contains('summary') ? next.textContent.replace(/\s+/g, ' ').trim() : null;
  return f;
}
var frame = document.getElementById('f');
frame.addEventListener('load', function () {
  var out = { report: REPORTS[results.length] };
  try {
    var d = this.contentDocument;
    var svgs = Array.from(d.querySelectorAll('figure svg'));
    out.plots = svgs.map(function (s) {
      var r = s.getBoundingClientRect();
      return { width: r.width, height: r.height,
               shapes: s.querySelectorAll('path,polyline,line,rect,circle,text').length };
    });
    out.tables = Array.from(d.querySelectorAll('table')).map(function (t) {
      return t.querySelectorAll('tbody tr').length;
    });
    out.headings = Array.from(d.querySelectorAll('h2')).map(function (h) { return h.textContent; });
    out.title = d.title;
    out.faults = readability(d, this.contentWindow);
  } catch (e) { out.error = String(e); }
  results.push(out);
  if (results.length < REPORTS.length) {
    frame.src = REPORTS[results.length];
  } else {
    document.getElementById('result').textContent = JSON.stringify(results);
  }
});
frame.src = REPORTS[0];
</script></body></html>"#;

/// What the browser saw of each report (one Chromium run for all of them).
fn probe(browser: &Path, reports: &[PathBuf]) -> Vec<serde_json::Value> {
    let dir = tempfile::tempdir().unwrap();
    let urls: Vec<String> = reports
        .iter()
        .map(|r| format!("file://{}", r.canonicalize().unwrap().display()))
        .collect();
    let page = dir.path().join("probe.html");
    std::fs::write(
        &page,
        PROBE.replace("@REPORTS@", &serde_json::to_string(&urls).unwrap()),
    )
    .unwrap();
    let (dom, log) = chromium(browser, &page, &["--dump-dom"]);
    // The report has no scripts: any console message (error, warning, log) is a fault,
    // and so is an uncaught exception in the probe.
    let console: Vec<&str> = log
        .lines()
        .filter(|l| l.contains(":CONSOLE") || l.contains("Uncaught"))
        .collect();
    assert!(console.is_empty(), "console messages: {console:#?}");
    let start = dom.find("<pre id=\"result\">").expect("probe in the DOM") + 17;
    let end = start + dom[start..].find("</pre>").unwrap();
    let json = dom[start..end]
        .replace("&quot;", "\"")
        .replace("&lt;", "<")
        .replace("&gt;", ">")
        .replace("&amp;", "&");
    let doc: serde_json::Value =
        serde_json::from_str(&json).unwrap_or_else(|e| panic!("probe result {json}: {e}"));
    let all = doc.as_array().cloned().unwrap_or_default();
    assert_eq!(all.len(), reports.len(), "every report probed: {json}");
    all
}

/// The readability faults of one probed report, as sentences (empty: readable).
fn readability_faults(seen: &serde_json::Value) -> Vec<String> {
    let f = &seen["faults"];
    let mut out = Vec::new();
    if !seen["error"].is_null() {
        out.push(format!("the probe failed: {}", seen["error"]));
    }
    for (key, what) in [
        ("markdown", "text still in Markdown syntax"),
        ("overwide", "elements wider than the page"),
        ("left_numbers", "numbers not right-aligned"),
        ("wrapped_dates", "dates broken over two lines"),
    ] {
        let items = f[key].as_array().cloned().unwrap_or_default();
        if !items.is_empty() {
            let shown: Vec<String> = items.iter().take(4).map(|v| v.to_string()).collect();
            out.push(format!("{} {what}, e.g. {}", items.len(), shown.join("; ")));
        }
    }
    if f["summary"].is_null() {
        out.push("no summary box right after the title".into());
    }
    out
}

fn assert_readable(seen: &[serde_json::Value]) {
    let faults: Vec<String> = seen
        .iter()
        .flat_map(|s| {
            readability_faults(s)
                .into_iter()
                .map(move |f| format!("{}: {f}", s["report"]))
        })
        .collect();
    assert!(
        faults.is_empty(),
        "unreadable reports:\n{}",
        faults.join("\n")
    );
}

/// Run headless Chromium on `page` with a fresh profile; returns (DOM, stderr).
fn chromium(browser: &Path, page: &Path, extra: &[&str]) -> (String, String) {
    let profile = tempfile::tempdir().unwrap();
    let out = Command::new(browser)
        .args([
            "--headless",
            "--no-sandbox",
            "--disable-gpu",
            "--disable-background-networking",
            "--disable-component-update",
            "--disable-sync",
            "--no-first-run",
            "--allow-file-access-from-files",
            "--enable-logging=stderr",
            "--v=0",
            "--virtual-time-budget=5000",
        ])
        .arg(format!("--user-data-dir={}", profile.path().display()))
        .args(extra)
        .arg(format!("file://{}", page.display()))
        .output()
        .expect("chromium runs");
    assert!(out.status.success(), "chromium failed: {}", stderr(&out));
    (
        String::from_utf8_lossy(&out.stdout).into_owned(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

/// The browser, or `None` when the test may be skipped (no browser, not in CI).
fn browser_or_skip(test: &str) -> Option<PathBuf> {
    let found = find_chromium();
    if found.is_none() {
        let in_ci = std::env::var_os("CI").is_some_and(|v| !v.is_empty());
        assert!(
            !in_ci,
            "CI is set but no Chromium was found: install it (apt-get install -y chromium) or set APSIS_CHROMIUM"
        );
        eprintln!(
            "SKIPPED {test}: no chromium on PATH and CI not set \
             (apt-get install -y chromium, or set APSIS_CHROMIUM)"
        );
    }
    found
}

#[test]
fn the_html_report_renders_in_chromium_with_its_plot_and_tables() {
    let Some(browser) = browser_or_skip("the_html_report_renders_in_chromium") else {
        return;
    };
    let dir = tempfile::tempdir().unwrap();
    let p = problem("fermi-2022-table2.toml");
    let run = apsis(
        dir.path(),
        &["evaluate", p.to_str().unwrap(), "-o", "out", "-q"],
    );
    assert!(run.status.success(), "{}", stderr(&run));
    let out = dir.path().join("out").canonicalize().unwrap();
    let seen = probe(&browser, &[out.join("evaluate-report.html")]);
    let doc = &seen[0];
    eprintln!("browser saw: {doc}");
    assert!(doc["error"].is_null(), "{doc}");
    assert_eq!(doc["title"], "apsis evaluate: fermi-2022-table2");
    let plots = doc["plots"].as_array().unwrap();
    assert!(!plots.is_empty(), "the plots are embedded: {doc}");
    for plot in plots {
        assert!(plot["width"].as_f64().unwrap() > 300.0, "{plot}");
        assert!(plot["height"].as_f64().unwrap() > 150.0, "{plot}");
        assert!(
            plot["shapes"].as_u64().unwrap() > 50,
            "the plot is drawn: {plot}"
        );
    }
    let tables: Vec<u64> = doc["tables"]
        .as_array()
        .unwrap()
        .iter()
        .map(|t| t.as_u64().unwrap())
        .collect();
    // The five burns, and the data files used (gravity, EOP C04 and its finals2000A
    // continuation, space weather).
    assert!(tables.contains(&5), "burn table: {tables:?}");
    assert!(tables.contains(&4), "data files table: {tables:?}");
    let headings: Vec<&str> = doc["headings"]
        .as_array()
        .unwrap()
        .iter()
        .filter_map(|h| h.as_str())
        .collect();
    for h in ["Models", "Plots", "Data files used", "Inputs echoed"] {
        assert!(headings.contains(&h), "{h} section: {headings:?}");
    }
    assert_readable(&seen);
    // The summary box answers the command's question: the reserve, and the deorbit
    // that sets it (the margin of tests/campaign_eol.rs, 11.84 kg, is MET).
    let summary = doc["faults"]["summary"].as_str().unwrap();
    for what in ["Status", "Fuel", "End-of-life margin", "MET", "Deorbit"] {
        assert!(summary.contains(what), "summary lacks {what}: {summary}");
    }
    // A screenshot of the report itself is a picture, not a blank page.
    let shot = out.join("shot.png");
    chromium(
        &browser,
        &out.join("evaluate-report.html"),
        &[
            &format!("--screenshot={}", shot.display()),
            "--window-size=1100,1400",
        ],
    );
    let png = std::fs::read(&shot).expect("screenshot written");
    assert_eq!(&png[1..4], b"PNG");
    assert!(
        png.len() > 30_000,
        "screenshot of {} bytes looks blank",
        png.len()
    );
}

/// A fresh `propagate` report and the committed reports of the other commands (the
/// README's commands regenerate them) are readable too.
#[test]
fn every_command_report_is_readable_in_chromium() {
    let Some(browser) = browser_or_skip("every_command_report_is_readable") else {
        return;
    };
    let dir = tempfile::tempdir().unwrap();
    let p = problem("fermi-2022-appendix-a.toml");
    let run = apsis(
        dir.path(),
        &["propagate", p.to_str().unwrap(), "-o", "out", "-q"],
    );
    assert!(run.status.success(), "{}", stderr(&run));
    let mut reports = vec![dir.path().join("out").join("propagate-report.html")];
    for committed in [
        "fermi-2022-appendix-a-burn/target-report.html",
        "fermi-2022-table2/eol-report.html",
        "fermi-2022-optimized/optimize-report.html",
        "fermi-2022-optimized/optimize-trade-report.html",
        "fermi-2022-appendix-a-mc/montecarlo-report.html",
    ] {
        reports.push(common::root().join("results").join(committed));
    }
    let seen = probe(&browser, &reports);
    assert_readable(&seen);
}

/// The checks on any report: `APSIS_REPORT_UNDER_TEST=path/to/x-report.html cargo test
/// --release --test suite browser_report:: -- --ignored`. Run on a report of the
/// commit before issue 28, it fails (raw `**`, tables off the page, numbers left).
#[test]
#[ignore = "needs APSIS_REPORT_UNDER_TEST=FILE"]
fn the_report_under_test_is_readable() {
    let file = std::env::var_os("APSIS_REPORT_UNDER_TEST")
        .expect("set APSIS_REPORT_UNDER_TEST to the report to check");
    let browser = find_chromium().expect("a Chromium (APSIS_CHROMIUM or on PATH)");
    let seen = probe(&browser, &[PathBuf::from(file)]);
    eprintln!("browser saw: {}", seen[0]);
    assert_readable(&seen);
}
