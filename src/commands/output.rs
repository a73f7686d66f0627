//! What every runner shares: the output folder (`--output`, claimed for its problem
//! file, [`super::identity`]), the review report `<command>-report.{md,html}` with the
//! plots the run wrote, the document printed on stdout in the chosen `--format`, and
//! `run.log`. **Invariant:** results carry no timings or dates, so a re-run leaves them
//! byte for byte unchanged; the wall time goes to `run.log`.

use std::path::PathBuf;

use super::{identity, report_json, report_stem, summary, Common, Format};
use crate::report::document::code_span;

/// The output folder of a run: `--output`, else `results/<problem name>/`.
pub fn output_dir(common: &Common, problem: &crate::schema::problem::Problem) -> PathBuf {
    common.output.clone().unwrap_or_else(|| {
        let name = problem.name.clone().unwrap_or_else(|| {
            problem
                .source_path
                .file_stem()
                .map(|s| s.to_string_lossy().into_owned())
                .unwrap_or_else(|| "run".into())
        });
        PathBuf::from("results").join(name)
    })
}

/// [`output_dir`], checked writable before any work ([`crate::files::atomic::check_writable`]).
pub fn writable_output_dir(
    common: &Common,
    problem: &crate::schema::problem::Problem,
) -> crate::Result<PathBuf> {
    let out = output_dir(common, problem);
    crate::files::atomic::check_writable(&out)?;
    Ok(out)
}

/// When a run started: its wall time goes to the run log.
#[derive(Debug, Clone, Copy)]
pub struct RunClock {
    clock: std::time::Instant,
}

impl RunClock {
    /// Now.
    pub fn start() -> Self {
        Self {
            clock: std::time::Instant::now(),
        }
    }
}

/// Load the problem file and claim its output folder (see [`identity`]).
pub fn load(
    common: &Common,
    file: &std::path::Path,
) -> crate::Result<(crate::schema::problem::Problem, PathBuf)> {
    let problem = crate::schema::problem::Problem::from_file(file)?;
    problem.refuse_opm_maneuvers()?;
    load_output(common, problem)
}

/// The output folder of a loaded problem, claimed for it.
pub fn load_output(
    common: &Common,
    problem: crate::schema::problem::Problem,
) -> crate::Result<(crate::schema::problem::Problem, PathBuf)> {
    let out = writable_output_dir(common, &problem)?;
    identity::claim(&out, &problem.source_path, common.force)?;
    Ok((problem, out))
}

/// A CSV product of a run, for `--format csv`.
pub fn read_csv(path: &std::path::Path) -> crate::Result<String> {
    std::fs::read_to_string(path).map_err(|e| crate::ApsisError::io(path, e))
}

/// Append one line to `run.log` in the output folder: when, which apsis, which command
/// on which file, and the wall time. Timings and dates live here rather than in the
/// results, so that re-running a command on the same inputs leaves the results byte
/// for byte as they were (`run.log` is not tracked). A log that cannot be written is
/// not worth failing a finished run for.
pub fn log_run(
    out: &std::path::Path,
    command: &str,
    problem: &crate::schema::problem::Problem,
    clock: RunClock,
) {
    use std::io::Write as _;
    let now = hifitime::Epoch::now()
        .map(crate::time::format_iso_utc)
        .unwrap_or_else(|_| "unknown date".into());
    let line = format!(
        "{now} UTC  apsis {} {command} {}: {:.2} s wall\n",
        env!("CARGO_PKG_VERSION"),
        problem.source_path.display(),
        clock.clock.elapsed().as_secs_f64()
    );
    if let Ok(mut f) = std::fs::OpenOptions::new()
        .create(true)
        .append(true)
        .open(out.join("run.log"))
    {
        let _ = f.write_all(line.as_bytes());
    }
    record_identity(out, problem);
}

/// Record, once a run's results are written, which problem file they are of
/// ([`identity`]); like the log, a record that cannot be written does not fail the run.
pub fn record_identity(out: &std::path::Path, problem: &crate::schema::problem::Problem) {
    if let Ok(id) = identity::Identity::of(&problem.source_path) {
        let _ = id.record(out);
    }
}

/// The self-contained review report of a run (`<command>-report.md` and
/// `<command>-report.html` in `out`, so that commands sharing a folder keep their own):
/// the summary box, the models in use, the command's Markdown summary, the SVG plots
/// this run wrote (embedded in the HTML), the data files used with their SHA-256, and
/// the problem file echoed.
pub struct RunReport<'a> {
    /// The command, as in `optimize --trade`.
    pub command: &'static str,
    /// The report's title.
    pub title: String,
    /// Its first paragraph (the folder is added).
    pub intro: String,
    /// The summary box.
    pub summary: summary::Summary,
    /// The problem, when its file was found.
    pub problem: Option<&'a crate::schema::problem::Problem>,
}

impl<'a> RunReport<'a> {
    /// The review report of `command` on `problem`.
    pub fn of(
        problem: &'a crate::schema::problem::Problem,
        command: &'static str,
        summary: &summary::Summary,
    ) -> Self {
        let name = problem.name.clone().unwrap_or_else(|| "problem".into());
        Self {
            command,
            title: format!("apsis {command}: {name}"),
            intro: format!(
                "apsis {} {command} on {}.",
                env!("CARGO_PKG_VERSION"),
                code_span(&problem.source_path.display().to_string()),
            ),
            summary: summary.clone(),
            problem: Some(problem),
        }
    }

    /// Write it into `out`, embedding the plots written since `before`.
    pub fn write(
        &self,
        markdown: &str,
        out: &std::path::Path,
        before: &PlotSnapshot,
    ) -> crate::Result<()> {
        use crate::report::document::{describe_data_file, Report};
        let mut r = Report::new(&self.title);
        r.summary(&self.summary);
        r.paragraph(&format!(
            "{} Files in {}.",
            self.intro,
            code_span(&out.display().to_string())
        ));
        if let Some(problem) = self.problem {
            r.heading(2, "Models");
            r.list(&crate::scenario::models_in_use(problem));
        }
        r.markdown_section(markdown);
        let plots = before.written_since(out);
        if !plots.is_empty() {
            r.heading(2, "Plots");
        }
        for p in &plots {
            if let Ok(svg) = std::fs::read_to_string(p) {
                let file = p
                    .file_name()
                    .map(|f| f.to_string_lossy().into_owned())
                    .unwrap_or_default();
                r.image(&file, &file, &svg);
            }
        }
        if let Some(problem) = self.problem {
            r.markdown_section(&crate::data::usage::section_markdown());
            let files: Vec<_> = crate::scenario::data_files_in_use(problem)
                .iter()
                .filter_map(|p| describe_data_file(p).ok())
                .collect();
            r.data_files(&files);
            let text = std::fs::read_to_string(&problem.source_path).unwrap_or_default();
            r.inputs_echoed(&problem.source_path.display().to_string(), &text);
        }
        r.write(out, &report_stem(self.command))
    }
}

/// The SVG plots in a folder before a run, so that the run's report embeds the plots
/// this run wrote and not those of another command sharing the folder. Atomic writes
/// replace a file by a new one, so a plot the run rewrote has a new inode (Unix) or a
/// new modification time.
pub struct PlotSnapshot(std::collections::BTreeMap<PathBuf, (Option<std::time::SystemTime>, u64)>);

impl PlotSnapshot {
    /// The SVG files in `out` now.
    pub fn of(out: &std::path::Path) -> Self {
        Self(svg_stamps(out))
    }

    /// The SVG files in `out` new or rewritten since the snapshot, in name order.
    pub fn written_since(&self, out: &std::path::Path) -> Vec<PathBuf> {
        svg_stamps(out)
            .into_iter()
            .filter(|(p, stamp)| self.0.get(p) != Some(stamp))
            .map(|(p, _)| p)
            .collect()
    }
}

/// Modification time and inode (0 off Unix) of every SVG file in `out`.
fn svg_stamps(
    out: &std::path::Path,
) -> std::collections::BTreeMap<PathBuf, (Option<std::time::SystemTime>, u64)> {
    let Ok(dir) = std::fs::read_dir(out) else {
        return Default::default();
    };
    dir.filter_map(|e| e.ok())
        .map(|e| e.path())
        .filter(|p| p.extension().map(|x| x == "svg").unwrap_or(false))
        .filter_map(|p| {
            let m = std::fs::metadata(&p).ok()?;
            #[cfg(unix)]
            let ino = std::os::unix::fs::MetadataExt::ino(&m);
            #[cfg(not(unix))]
            let ino = 0;
            Some((p, (m.modified().ok(), ino)))
        })
        .collect()
}

/// Print a report in the chosen format: JSON, the Markdown summary, the command's
/// main table as CSV, or (text) the summary laid out for a terminal.
pub fn emit<T: serde::Serialize>(
    common: &Common,
    report: &T,
    markdown: &str,
    csv: &str,
    out: &std::path::Path,
) -> crate::Result<()> {
    match common.format {
        Format::Json => print_out(&format!(
            "{}\n",
            serde_json::to_string_pretty(&report_json(report)?)
                .map_err(|e| crate::ApsisError::Numerical(format!("JSON output: {e}")))?
        )),
        Format::Markdown => print_out(&format!(
            "{}\n",
            crate::data::usage::with_markdown(markdown)
        )),
        Format::Csv => print_out(csv),
        Format::Text => {
            if !common.quiet {
                print_out(&format!(
                    "{}\nWrote {}\n",
                    crate::report::document::text_from_markdown(
                        &crate::data::usage::with_markdown(markdown)
                    ),
                    out.display()
                ));
            }
        }
    }
    Ok(())
}

/// Write to stdout. A closed pipe (`apsis ... | head`) only means the reader has seen
/// enough: the results are already written, so it is not an error.
pub fn print_out(text: &str) {
    use std::io::Write as _;
    let mut out = std::io::stdout().lock();
    let _ = out.write_all(text.as_bytes()).and_then(|_| out.flush());
}
