//! The HTML review report is a web page, so it is tested in a real browser (issue 13):
//! headless Chromium renders `evaluate-report.html` of a fresh run, and the test checks
//! that nothing was logged to the console and that the plot and the tables are there
//! and laid out (non-zero size, drawn shapes, table rows).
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

/// A page that loads the report in a frame and writes what it finds as JSON into
/// `<pre id="result">` (same folder, so `--allow-file-access-from-files` lets it look).
const PROBE: &str = r#"<!DOCTYPE html><html><head><meta charset="utf-8"></head><body>
<pre id="result">not loaded</pre>
<iframe id="f" src="evaluate-report.html" width="1200" height="900"></iframe>
<script>
document.getElementById('f').addEventListener('load', function () {
  var out = {};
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
  } catch (e) { out.error = String(e); }
  document.getElementById('result').textContent = JSON.stringify(out);
});
</script></body></html>"#;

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

#[test]
fn the_html_report_renders_in_chromium_with_its_plot_and_tables() {
    let Some(browser) = find_chromium() else {
        let in_ci = std::env::var_os("CI").is_some_and(|v| !v.is_empty());
        assert!(
            !in_ci,
            "CI is set but no Chromium was found: install it (apt-get install -y chromium) or set APSIS_CHROMIUM"
        );
        eprintln!(
            "SKIPPED the_html_report_renders_in_chromium: no chromium on PATH and CI not set \
             (apt-get install -y chromium, or set APSIS_CHROMIUM)"
        );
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
    let probe = out.join("probe.html");
    std::fs::write(&probe, PROBE).unwrap();
    let (dom, log) = chromium(&browser, &probe, &["--dump-dom"]);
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
        .replace("&amp;", "&");
    let doc: serde_json::Value =
        serde_json::from_str(&json).unwrap_or_else(|e| panic!("probe result {json}: {e}"));
    eprintln!("browser saw: {doc}");
    assert!(doc["error"].is_null(), "{doc}");
    assert_eq!(doc["title"], "apsis evaluate: fermi-2022-table2");
    let plots = doc["plots"].as_array().unwrap();
    assert_eq!(plots.len(), 1, "the altitude plot is embedded: {doc}");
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
