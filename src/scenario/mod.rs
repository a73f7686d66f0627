//! From a validated problem file to a ready-to-run propagator and initial state.
//!
//! This is where the problem file's choices turn into physical models: the
//! gravity field is read once, the Sun/Moon ephemeris and the precession-nutation
//! table are built over the scenario span, and everything is shared behind `Arc`s
//! so Monte Carlo trials and finite differences can clone a propagator cheaply and
//! change only the spacecraft coefficients.
//!
//! [`propagation`] flies the problem's initial state over its `[propagate]` span with
//! the OPM's own maneuvers (`apsis propagate`).

use std::path::{Path, PathBuf};
use std::sync::Arc;

use hifitime::{Duration, Epoch};
use nalgebra::Vector3;

use crate::bodies::SunMoonEphemeris;
use crate::constants::{MU_EARTH_KM3S2, R_EARTH_KM};
use crate::data::usage::{DataUsage, SourceUsage};
use crate::dynamics::drag::exponential::ExponentialAtmosphere;
use crate::dynamics::drag::jacchia_roberts::JacchiaRoberts;
use crate::dynamics::drag::{AtmosphereModel, CannonballDrag};
use crate::dynamics::gravity::{CentralTerm, SphericalHarmonicGravity};
use crate::dynamics::spaceweather::{CssiSection, CssiSpaceWeather, FluxSource};
use crate::dynamics::srp::{ShadowModel, SolarRadiationPressure, SrpSettings};
use crate::dynamics::third_body::ThirdBody;
use crate::dynamics::ForceModel;
use crate::elements::kepler::KeplerianElements;
use crate::elements::mean::{mean_to_osculating, BrouwerModel, MeanElements};
use crate::frames::eop::{EopProvenance, EopTable};
use crate::frames::fk5::EarthOrientation;
use crate::propagate::{Dynamics, Propagator, PropagatorSettings};
use crate::schema::problem::{
    ApsidesConfig, AtmosphereChoice, DragConfig, InitialStateConfig, Problem, SpaceWeatherChoice,
};
use crate::{ApsisError, Result, SpacecraftState};

pub mod propagation;

/// The bundled EGM96 field (degree and order 70).
pub const BUNDLED_GRAVITY: &str = "gravity/EGM96_70.gfc";
/// The bundled IERS EOP extract (C04; the default continues it by
/// [`crate::data::store::BUNDLED_EOP_FINALS`]).
pub const BUNDLED_EOP: &str = crate::data::store::BUNDLED_EOP_C04;
/// The bundled CSSI space-weather extract (`SW-All.csv`).
pub const BUNDLED_SPACE_WEATHER: &str = crate::data::store::BUNDLED_SPACE_WEATHER;

/// Spacecraft coefficients that Monte Carlo trials perturb.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SpacecraftCoefficients {
    /// Drag coefficient Cd (dimensionless).
    pub cd: f64,
    /// Radiation pressure coefficient Cr (dimensionless).
    pub cr: f64,
}

/// The parts of a force model that do not change between trials.
#[derive(Debug, Clone)]
pub struct ModelLibrary {
    gravity: Arc<SphericalHarmonicGravity>,
    earth: Arc<crate::frames::fk5::InterpolatedEarthOrientation>,
    ephemeris: Arc<SunMoonEphemeris>,
    flux: Option<FluxSource>,
    atmosphere: Option<AtmosphereChoice>,
    third_bodies: Vec<String>,
    srp: Option<(f64, bool)>,
    drag_area_m2: f64,
    srp_area_m2: f64,
    /// Data files used, for reports.
    pub data_files: Vec<PathBuf>,
    /// What the run's EOP and space weather rest on (also noted for the reports in
    /// [`crate::data::usage`]).
    pub data_usage: DataUsage,
}

/// The data files a problem's models read: the gravity field, the EOP table (unless
/// `eop_file = "none"`) and, with CSSI space weather, the space-weather file.
pub fn data_files_in_use(problem: &Problem) -> Vec<PathBuf> {
    let fm = &problem.force_model;
    let bundled = crate::files::paths::bundled_data;
    let mut files = vec![match &fm.gravity.file {
        Some(f) => problem.resolve_path(f),
        None => bundled(BUNDLED_GRAVITY),
    }];
    match fm.eop_file.as_deref() {
        Some("none") => {}
        Some(f) => files.push(problem.resolve_path(f)),
        None => {
            // The default EOP: the bundled C04 continued by finals2000A (see
            // `data::store::default_eop`).
            files.push(bundled(BUNDLED_EOP));
            files.push(crate::data::store::DataKind::EopFinals.default_path());
        }
    }
    if let Some(d) = &fm.drag {
        if d.space_weather == SpaceWeatherChoice::Cssi {
            files.push(match &d.space_weather_file {
                Some(f) => problem.resolve_path(f),
                None => crate::data::store::DataKind::SpaceWeather.default_path(),
            });
        }
    }
    files
}

/// The models of a run in words, for the header of every report: gravity field,
/// atmosphere and its space-weather source, Earth orientation, solar radiation
/// pressure and third bodies, each with the file it reads.
pub fn models_in_use(problem: &Problem) -> Vec<String> {
    let fm = &problem.force_model;
    let files = data_files_in_use(problem);
    let file_name = |p: &PathBuf| {
        p.file_name()
            .map(|f| f.to_string_lossy().into_owned())
            .unwrap_or_default()
    };
    let mut lines = vec![format!(
        "Gravity: {} degree {} order {} (`{}`)",
        if fm.gravity.file.is_none() {
            "EGM96"
        } else {
            "spherical harmonics"
        },
        fm.gravity.degree,
        fm.gravity.order,
        file_name(&files[0])
    )];
    lines.push(match &fm.drag {
        None => "Drag: off".into(),
        Some(d) => {
            let atmosphere = match d.model {
                AtmosphereChoice::JacchiaRoberts => "Jacchia-Roberts atmosphere",
                AtmosphereChoice::Exponential => "piecewise exponential atmosphere (Vallado)",
            };
            let weather = match d.space_weather {
                SpaceWeatherChoice::Constant => format!(
                    "constant space weather F10.7 {} sfu, F10.7A {} sfu, Kp {}",
                    d.f107, d.f107a, d.kp
                ),
                SpaceWeatherChoice::Cssi => format!(
                    "CSSI space weather from `{}`{}",
                    files.last().map(file_name).unwrap_or_default(),
                    if d.allow_constant_fallback {
                        format!(
                            " (outside its coverage: constant F10.7 {}, F10.7A {}, Kp {})",
                            d.f107, d.f107a, d.kp
                        )
                    } else {
                        String::new()
                    }
                ),
            };
            format!("Drag: cannonball, {atmosphere}, {weather}")
        }
    });
    lines.push(match fm.eop_file.as_deref() {
        Some("none") => {
            "Earth orientation: IAU-1976/1980 (FK5) without EOP (UT1-UTC and polar motion zero)"
                .into()
        }
        _ => format!(
            "Earth orientation: IAU-1976/1980 (FK5, as GMAT) with IERS EOP from `{}`",
            file_name(&files[1])
        ),
    });
    lines.push(match &fm.srp {
        None => "Solar radiation pressure: off".into(),
        Some(srp) => format!(
            "Solar radiation pressure: cannonball, {} W/m^2 at 1 AU, {}",
            srp.flux_w_m2,
            if srp.shadow {
                "conical Earth shadow"
            } else {
                "no shadow"
            }
        ),
    });
    lines.push(if fm.third_bodies.is_empty() {
        "Third bodies: none".into()
    } else {
        format!("Third bodies: {}", fm.third_bodies.join(", "))
    });
    lines
}

impl ModelLibrary {
    /// The run's Earth orientation (FK5 with the run's EOP, interpolated).
    pub fn earth(&self) -> &crate::frames::fk5::InterpolatedEarthOrientation {
        &self.earth
    }

    /// Load the models a problem asks for, valid over `[start, end]` (padded by a day).
    pub fn load(problem: &Problem, start: Epoch, end: Epoch) -> Result<Self> {
        let fm = &problem.force_model;
        let mut data_files = Vec::new();
        let run = RunSpan {
            problem,
            ctx: problem.source_path.display().to_string(),
            start,
            end,
        };
        let gravity = run.gravity(&mut data_files)?;
        let iso = crate::time::format_iso_utc;
        let mut usage = DataUsage {
            run_start_utc: iso(start),
            run_end_utc: iso(end),
            ..DataUsage::default()
        };
        let eop = run.read_eop(&mut data_files)?;
        let pad = Duration::from_days(1.0);
        let (mut s, mut e) = (start - pad, end + pad);
        let eop = match eop {
            Some(table) => Some(run.fit_eop(table, &mut usage, &mut s, &mut e)?),
            None => {
                usage.eop = Some(SourceUsage {
                    source: "none".into(),
                    spans: Vec::new(),
                    used: vec!["UT1-UTC and polar motion set to zero".into()],
                    note: None,
                });
                None
            }
        };
        let earth = EarthOrientation::new(eop).interpolated(s, e, Duration::from_hours(1.0))?;
        let ephemeris = SunMoonEphemeris::new(s, e)?;
        let (flux, atmosphere) = match &fm.drag {
            None => (None, None),
            Some(d) => (
                Some(run.flux(d, &mut usage, &mut data_files)?),
                Some(d.model),
            ),
        };
        crate::data::usage::note(&usage);
        Ok(Self {
            gravity: Arc::new(gravity),
            earth: Arc::new(earth),
            ephemeris: Arc::new(ephemeris),
            flux,
            atmosphere,
            third_bodies: fm.third_bodies.clone(),
            srp: fm.srp.as_ref().map(|s| (s.flux_w_m2, s.shadow)),
            drag_area_m2: problem.spacecraft.drag_area_m2,
            srp_area_m2: problem.spacecraft.srp_area_m2,
            data_files,
            data_usage: usage,
        })
    }

    /// The gravity field (for the optimizer's energy bound, which needs its potential).
    pub fn gravity(&self) -> &Arc<SphericalHarmonicGravity> {
        &self.gravity
    }

    /// The same models with the space-weather inputs scaled (the Monte Carlo F10.7 / Ap
    /// uncertainty hook); unchanged when the force model has no drag.
    pub fn with_flux_scale(&self, scale: crate::dynamics::spaceweather::FluxScale) -> Result<Self> {
        let mut out = self.clone();
        if let Some(flux) = &self.flux {
            out.flux = Some(flux.scaled(scale)?);
        }
        Ok(out)
    }

    /// The atmosphere of the drag model, when the force model has drag.
    pub fn atmosphere(&self) -> Option<Box<dyn AtmosphereModel>> {
        let (flux, choice) = (self.flux.as_ref()?, self.atmosphere?);
        Some(match choice {
            AtmosphereChoice::JacchiaRoberts => Box::new(JacchiaRoberts::new(flux.clone())),
            AtmosphereChoice::Exponential => Box::new(ExponentialAtmosphere),
        })
    }

    /// The drag reference area, m^2.
    pub fn drag_area_m2(&self) -> f64 {
        self.drag_area_m2
    }

    /// The dynamics with the given spacecraft coefficients.
    pub fn dynamics(&self, coeffs: SpacecraftCoefficients) -> Result<Dynamics> {
        let mut forces: Vec<Arc<dyn ForceModel>> = vec![self.gravity.clone()];
        for b in &self.third_bodies {
            forces.push(Arc::new(match b.as_str() {
                "Sun" => ThirdBody::sun(),
                _ => ThirdBody::moon(),
            }));
        }
        if let Some((flux, shadow)) = self.srp {
            let settings = SrpSettings {
                cr: coeffs.cr,
                area_m2: self.srp_area_m2,
                flux_w_m2: flux,
                shadow: if shadow {
                    ShadowModel::Conical
                } else {
                    ShadowModel::None
                },
            };
            forces.push(Arc::new(SolarRadiationPressure::new(settings)?));
        }
        if let Some(atmosphere) = self.atmosphere() {
            forces.push(Arc::new(CannonballDrag::new(
                coeffs.cd,
                self.drag_area_m2,
                atmosphere,
            )?));
        }
        Ok(Dynamics {
            forces,
            earth: self.earth.clone(),
            ephemeris: self.ephemeris.clone(),
        })
    }
}

/// What the models are loaded for: the problem (its file names the keys in errors)
/// and the run's span.
struct RunSpan<'a> {
    problem: &'a Problem,
    ctx: String,
    start: Epoch,
    end: Epoch,
}

impl RunSpan<'_> {
    /// The gravity field of `force_model.gravity` (the bundled EGM96 by default),
    /// its file added to `data_files`. A data-file error caused by a key of the problem
    /// names the problem file and the key too, not only the data file.
    fn gravity(&self, data_files: &mut Vec<PathBuf>) -> Result<SphericalHarmonicGravity> {
        let (problem, ctx) = (self.problem, self.ctx.as_str());
        let fm = &problem.force_model;
        let gpath = match &fm.gravity.file {
            Some(f) => problem.resolve_path(f),
            None => crate::files::paths::bundled_data(BUNDLED_GRAVITY),
        };
        data_files.push(gpath.clone());
        // A data-file error caused by a key of the problem names the problem file and
        // the key too, not only the data file.
        SphericalHarmonicGravity::from_file(
            &gpath,
            fm.gravity.degree,
            fm.gravity.order,
            CentralTerm::Included,
        )
        .map_err(|e| match (&e, &fm.gravity.file) {
            (ApsisError::Io { .. }, Some(f)) => {
                ApsisError::invalid(ctx, "force_model.gravity.file", f, e.to_string())
            }
            // The default file missing is not the degree's fault: name the file and the
            // key that chose it (left out: the default).
            (ApsisError::Io { .. }, None) => ApsisError::invalid(
                ctx,
                "force_model.gravity.file",
                format!("(not given: the default {})", gpath.display()),
                e.to_string(),
            ),
            _ => ApsisError::invalid(
                ctx,
                "force_model.gravity.degree",
                format!("{} (order {})", fm.gravity.degree, fm.gravity.order),
                e.to_string(),
            ),
        })
    }

    /// The EOP table of `force_model.eop_file` (none for `"none"`, the bundled C04 +
    /// finals by default), its files added to `data_files`.
    fn read_eop(&self, data_files: &mut Vec<PathBuf>) -> Result<Option<EopTable>> {
        let (problem, ctx) = (self.problem, self.ctx.as_str());
        let fm = &problem.force_model;
        Ok(match fm.eop_file.as_deref() {
            Some("none") => None,
            Some(f) => {
                let p = problem.resolve_path(f);
                data_files.push(p.clone());
                Some(EopTable::from_file(&p).map_err(|e| {
                    ApsisError::invalid(ctx, "force_model.eop_file", f, e.to_string())
                })?)
            }
            None => {
                let (table, files) = crate::data::store::default_eop()?;
                data_files.extend(files);
                Some(table)
            }
        })
    }

    /// The EOP `table` checked against the run (extrapolated when allowed and needed),
    /// with its use noted in `usage`; the padded span `[s, e]` is cut to the table.
    fn fit_eop(
        &self,
        table: EopTable,
        usage: &mut DataUsage,
        s: &mut Epoch,
        e: &mut Epoch,
    ) -> Result<EopTable> {
        let (problem, ctx) = (self.problem, self.ctx.as_str());
        let fm = &problem.force_model;
        let (start, end) = (self.start, self.end);
        let iso = crate::time::format_iso_utc;
        let (start_mjd, end_mjd) = (crate::time::utc_mjd(start), crate::time::utc_mjd(end));
        let (_, table_last) = table.coverage_utc_mjd();
        let table = if fm.allow_eop_extrapolation && end_mjd + 1.0 > table_last {
            let extended = table.extrapolated(end_mjd + 1.0)?;
            let warning = format!(
                "the run ends {} UTC, after the end of the EOP table {} ({}): EOP \
                 extrapolated by a secular + annual + semi-annual + Chandler fit to its \
                 last three years (force_model.allow_eop_extrapolation = true)",
                iso(end),
                table.source().display(),
                crate::data::store::iso_date(table_last)
            );
            eprintln!("warning: {warning}");
            usage.warnings.push(warning);
            extended
        } else {
            table
        };
        let (first, last) = table.coverage_utc_mjd();
        let (first, last) = (Epoch::from_mjd_utc(first), Epoch::from_mjd_utc(last));
        check_coverage(
            ctx,
            problem,
            (start, end),
            (first, last),
            &format!("EOP table {}", table.source().display()),
            "run `apsis data update`, give another force_model.eop_file, set \
             force_model.allow_eop_extrapolation = true, or \"none\" to run without EOP",
        )?;
        // The day of margin either side of the run stays inside the table.
        *s = (*s).max(first);
        *e = (*e).min(last);
        let used = table.provenance_between(start_mjd, end_mjd);
        usage.predicted_eop = used.contains(&EopProvenance::Predicted);
        usage.extrapolated_eop = used.contains(&EopProvenance::Extrapolated);
        usage.eop = Some(SourceUsage {
            source: table.source().display().to_string(),
            spans: labelled(crate::data::store::eop_spans(&table), |k| k.label()),
            used: used.iter().map(|k| k.label().to_string()).collect(),
            note: None,
        });
        Ok(table)
    }

    /// The drag model's solar flux and geomagnetic index: constant, or the CSSI file
    /// checked against the run (with the constant fallback when allowed), its use noted
    /// in `usage` and its file added to `data_files`.
    fn flux(
        &self,
        d: &DragConfig,
        usage: &mut DataUsage,
        data_files: &mut Vec<PathBuf>,
    ) -> Result<FluxSource> {
        let (start, end) = (self.start, self.end);
        let iso = crate::time::format_iso_utc;
        let (start_mjd, end_mjd) = (crate::time::utc_mjd(start), crate::time::utc_mjd(end));
        let constant_usage = |note: Option<String>| SourceUsage {
            source: format!(
                "constant F10.7 {} / F10.7A {} / Kp {}",
                d.f107, d.f107a, d.kp
            ),
            spans: Vec::new(),
            used: vec!["constant".into()],
            note,
        };
        Ok(match d.space_weather {
            SpaceWeatherChoice::Constant => {
                usage.space_weather = Some(constant_usage(None));
                FluxSource::constant(d.f107, d.f107a, d.kp)?
            }
            SpaceWeatherChoice::Cssi => {
                let (p, sw) = self.read_cssi(d, data_files)?;
                // Check coverage now rather than fail mid-run.
                let covered = sw.jacchia_roberts_indices(start).is_ok()
                    && sw.jacchia_roberts_indices(end).is_ok();
                if covered {
                    note_cssi_usage(d, &p, &sw, (start_mjd, end_mjd), usage);
                    FluxSource::Cssi(Arc::new(sw))
                } else if d.allow_constant_fallback {
                    let warning = format!(
                        "{} does not cover {} to {}; using constant F10.7 {} / F10.7A {} / Kp {} \
                         (force_model.drag.allow_constant_fallback = true)",
                        p.display(),
                        iso(start),
                        iso(end),
                        d.f107,
                        d.f107a,
                        d.kp
                    );
                    eprintln!("warning: {warning}");
                    usage.warnings.push(warning.clone());
                    usage.space_weather = Some(constant_usage(Some("fallback".into())));
                    FluxSource::constant(d.f107, d.f107a, d.kp)?
                } else {
                    return Err(self.uncovered(&p, &sw));
                }
            }
        })
    }

    /// The CSSI space-weather file of `force_model.drag` (the data store's by default),
    /// added to `data_files`, with `monthly_kp` applied when given.
    fn read_cssi(
        &self,
        d: &DragConfig,
        data_files: &mut Vec<PathBuf>,
    ) -> Result<(PathBuf, CssiSpaceWeather)> {
        let problem = self.problem;
        let p = match &d.space_weather_file {
            Some(f) => problem.resolve_path(f),
            None => crate::data::store::DataKind::SpaceWeather.default_path(),
        };
        data_files.push(p.clone());
        // A reader's error names the data file; say also which
        // problem file and key chose it (issue 28 item 6).
        let mut sw = CssiSpaceWeather::from_file(&p).map_err(|e| {
            ApsisError::invalid(
                problem.source_path.display().to_string(),
                if d.space_weather_file.is_some() {
                    "force_model.drag.space_weather_file"
                } else {
                    "force_model.drag.space_weather (the default file)"
                },
                p.display(),
                e.to_string(),
            )
        })?;
        if let Some(kp) = d.monthly_kp {
            sw = sw.with_monthly_kp(kp)?;
        }
        Ok((p, sw))
    }

    /// Why a CSSI file `p` that does not cover the run (and no fallback allowed) is
    /// refused: the coverage check's error, else the lookup's, else a numerical error.
    fn uncovered(&self, p: &Path, sw: &CssiSpaceWeather) -> ApsisError {
        let (problem, ctx) = (self.problem, self.ctx.as_str());
        let (start, end) = (self.start, self.end);
        let (first, last) = sw.jacchia_roberts_coverage_mjd_utc();
        if let Err(e) = check_coverage(
            ctx,
            problem,
            (start, end),
            (Epoch::from_mjd_utc(first), Epoch::from_mjd_utc(last)),
            &format!("space-weather file {}", p.display()),
            "run `apsis data update`, or set \
             force_model.drag.allow_constant_fallback = true to use \
             the constant f107, f107a and kp",
        ) {
            return e;
        }
        // Covered by the day records but not by a lookup: report it
        // as the lookup does.
        if let Err(e) = sw.jacchia_roberts_indices(start) {
            return e;
        }
        if let Err(e) = sw.jacchia_roberts_indices(end) {
            return e;
        }
        ApsisError::Numerical(format!(
            "space-weather file {}: coverage check failed",
            p.display()
        ))
    }
}

/// Note in `usage` the CSSI file `p`'s use over the run's UTC MJDs `(start, end)`: which
/// sections (daily or monthly predicted) it reads, and the Kp of its monthly rows.
fn note_cssi_usage(
    d: &DragConfig,
    p: &Path,
    sw: &CssiSpaceWeather,
    (start_mjd, end_mjd): (f64, f64),
    usage: &mut DataUsage,
) {
    let used = sw.provenance_between(start_mjd, end_mjd);
    usage.daily_predicted_space_weather = used.contains(&CssiSection::DailyPredicted);
    usage.monthly_predicted_space_weather = used.contains(&CssiSection::MonthlyPredicted);
    let note = sw
        .monthly_kp()
        .filter(|_| usage.monthly_predicted_space_weather)
        .map(|kp| {
            let how = if d.monthly_kp.is_some() {
                "force_model.drag.monthly_kp"
            } else {
                "mean of the last 365 daily rows"
            };
            format!("Kp {kp:.2} on monthly-predicted days, {how}")
        });
    usage.space_weather = Some(SourceUsage {
        source: p.display().to_string(),
        spans: labelled(crate::data::store::space_weather_spans(sw), |k| k.label()),
        used: used.iter().map(|k| k.label().to_string()).collect(),
        note,
    });
}

/// Refuse a run `[start, end]` outside a data file's coverage `[first, last]`,
/// naming the problem file, the epoch field and both spans.
fn check_coverage(
    ctx: &str,
    problem: &Problem,
    (start, end): (Epoch, Epoch),
    (first, last): (Epoch, Epoch),
    what: &str,
    hint: &str,
) -> Result<()> {
    if start >= first && end <= last {
        return Ok(());
    }
    let iso = crate::time::format_iso_utc;
    let (field, value) = if start < first || start > last {
        (
            "initial_state.epoch".to_string(),
            problem.initial_state.epoch.clone(),
        )
    } else {
        (span_keys(problem), iso(end))
    };
    Err(ApsisError::invalid(
        ctx,
        field,
        value,
        format!(
            "the run {} to {} UTC is outside the coverage of {what} ({} to {} UTC); {hint}",
            iso(start),
            iso(end),
            iso(first),
            iso(last)
        ),
    ))
}

fn labelled<K: Copy>(
    spans: Vec<(K, crate::data::store::DaySpan)>,
    label: impl Fn(K) -> &'static str,
) -> Vec<(String, crate::data::store::DaySpan)> {
    spans
        .into_iter()
        .map(|(k, span)| (label(k).to_string(), span))
        .collect()
}

/// The keys of a problem that set how long its runs last, for a run end outside a
/// data file: the end is derived, so the message names what the user wrote.
fn span_keys(problem: &Problem) -> String {
    let mut keys = Vec::new();
    if let Some(p) = &problem.propagate {
        keys.push(if p.end_epoch.is_some() {
            "propagate.end_epoch"
        } else {
            "propagate.duration_s"
        });
    }
    if problem.target.is_some() {
        keys.push("target.goal_epoch");
    }
    let mut owned = Vec::new();
    if let Some(c) = &problem.campaign {
        // A burn's own epoch sets the span first (issue 28 item 6: the right key).
        for (i, b) in c.burns.iter().enumerate() {
            if b.ignition_epoch.is_some() {
                owned.push(format!("campaign.burns[{i}].ignition_epoch"));
            } else if b.not_before.is_some() {
                owned.push(format!("campaign.burns[{i}].not_before"));
            }
        }
        keys.push("campaign.checkout_interval_s");
        if c.final_coast_s.is_some() {
            keys.push("campaign.final_coast_s");
        }
    }
    owned.extend(keys.into_iter().map(String::from));
    if owned.is_empty() {
        "initial_state.epoch".into()
    } else {
        format!("the run's end (set by {})", owned.join(", "))
    }
}

/// A problem made ready to run.
#[derive(Debug, Clone)]
pub struct Scenario {
    /// The problem file.
    pub problem: Problem,
    /// Initial state (EME2000, epoch in UTC).
    pub initial: SpacecraftState,
    /// Shared models.
    pub library: ModelLibrary,
    /// Nominal spacecraft coefficients (from `[spacecraft]`).
    pub coefficients: SpacecraftCoefficients,
    /// Integrator settings (from `[integrator]`).
    pub settings: PropagatorSettings,
}

impl Scenario {
    /// Build from a problem, with models valid from the initial epoch to `end`.
    pub fn new(problem: Problem, end: Epoch) -> Result<Self> {
        let initial = initial_state(&problem)?;
        let start = initial.epoch.min(end);
        let library = ModelLibrary::load(&problem, start, initial.epoch.max(end))?;
        let coefficients = SpacecraftCoefficients {
            cd: problem.spacecraft.cd,
            cr: problem.spacecraft.cr,
        };
        let i = &problem.integrator;
        let settings = PropagatorSettings {
            rel_tol: i.rel_tol,
            abs_tol: i.abs_tol,
            max_step_s: i.max_step_s,
            coast_step_s: i.coast_method.coast_step_s(i.coast_step_s),
            ..PropagatorSettings::default()
        };
        Ok(Self {
            problem,
            initial,
            library,
            coefficients,
            settings,
        })
    }

    /// The propagator with the nominal coefficients.
    pub fn propagator(&self) -> Result<Propagator> {
        self.propagator_with(self.coefficients)
    }

    /// The propagator with other spacecraft coefficients.
    pub fn propagator_with(&self, c: SpacecraftCoefficients) -> Result<Propagator> {
        Ok(Propagator::new(
            Arc::new(self.library.dynamics(c)?),
            self.settings,
        ))
    }
}

/// The initial state of a problem in EME2000, checked to be a bound orbit above the surface.
pub fn initial_state(problem: &Problem) -> Result<SpacecraftState> {
    let ctx = problem.source_path.display().to_string();
    let st = &problem.initial_state;
    let epoch = crate::time::parse_epoch(&st.epoch)?;
    let (r, v) = if let (Some(p), Some(v)) = (st.position_km, st.velocity_kms) {
        (Vector3::from(p), Vector3::from(v))
    } else if let Some(k) = &st.keplerian {
        KeplerianElements {
            sma_km: k.sma_km,
            ecc: k.ecc,
            inc_rad: k.inc_deg.to_radians(),
            raan_rad: k.raan_deg.to_radians(),
            argp_rad: k.argp_deg.to_radians(),
            ta_rad: k.ta_deg.to_radians(),
        }
        .to_cartesian(MU_EARTH_KM3S2)?
    } else if let Some(a) = &st.apsides {
        apsides_state(a)?
    } else {
        return Err(ApsisError::invalid(
            &ctx,
            "initial_state",
            "none",
            "no state given",
        ));
    };
    check_bound(&ctx, st, &r, &v)?;
    Ok(SpacecraftState {
        epoch,
        position_km: r,
        velocity_kms: v,
        mass_kg: problem.spacecraft.total_mass_kg,
    })
}

/// The EME2000 position and velocity of an orbit given by its apsis altitudes
/// (`[initial_state.apsides]`): `a = (rp + ra) / 2`, `e = (ra - rp) / (ra + rp)`, the
/// elements Brouwer-Lyddane mean (converted to osculating) or osculating.
fn apsides_state(a: &ApsidesConfig) -> Result<(Vector3<f64>, Vector3<f64>)> {
    let rp = R_EARTH_KM + a.perigee_alt_km;
    let ra = R_EARTH_KM + a.apogee_alt_km;
    let sma_km = 0.5 * (rp + ra);
    let ecc = (ra - rp) / (ra + rp);
    let ta = a.ta_deg.to_radians();
    Ok(if a.mean {
        let m = crate::elements::kepler::mean_from_true_anomaly(ta, ecc);
        let mean = MeanElements::new(
            sma_km,
            ecc,
            a.inc_deg.to_radians(),
            a.raan_deg.to_radians(),
            a.argp_deg.to_radians(),
            m,
        );
        mean_to_osculating(&BrouwerModel::earth(), &mean)?.to_cartesian(MU_EARTH_KM3S2)?
    } else {
        KeplerianElements {
            sma_km,
            ecc,
            inc_rad: a.inc_deg.to_radians(),
            raan_rad: a.raan_deg.to_radians(),
            argp_rad: a.argp_deg.to_radians(),
            ta_rad: ta,
        }
        .to_cartesian(MU_EARTH_KM3S2)?
    })
}

/// Refuse a state `(r, v)` that is not a bound orbit with its perigee above the
/// surface, naming the keys it came from.
fn check_bound(
    ctx: &str,
    st: &InitialStateConfig,
    r: &Vector3<f64>,
    v: &Vector3<f64>,
) -> Result<()> {
    // The keys the state came from, for the messages below (issue 28 item 6).
    let input = if st.position_km.is_some() {
        "initial_state.velocity_kms (with position_km)"
    } else if st.keplerian.is_some() {
        "initial_state.keplerian (sma_km, ecc)"
    } else {
        "initial_state.apsides"
    };
    let osc = KeplerianElements::from_cartesian(r, v, MU_EARTH_KM3S2)?;
    if osc.ecc.is_nan() || osc.ecc >= 1.0 {
        return Err(ApsisError::invalid(
            ctx,
            input,
            format!("e = {:.6}", osc.ecc),
            "not a bound orbit",
        ));
    }
    let rp = osc.sma_km * (1.0 - osc.ecc);
    if rp < R_EARTH_KM {
        return Err(ApsisError::invalid(
            ctx,
            input,
            match (st.position_km, st.velocity_kms) {
                (Some(p), Some(v)) => format!("{v:?} km/s at {p:?} km"),
                _ => "the elements given".to_string(),
            },
            format!(
                "this state's orbit has its perigee {:.3} km below the Earth's surface (perigee altitude {:.3} km): check the velocity's signs and units",
                R_EARTH_KM - rp,
                rp - R_EARTH_KM
            ),
        ));
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Osculating apsides at perigee (`ta = 0`): the state is at `rp = Re + hp` with the
    /// vis-viva speed `sqrt(mu (2 / rp - 1 / a))`, `a = Re + (hp + ha) / 2`, and
    /// `r x v` at the inclination.
    #[test]
    fn osculating_apsides_give_the_vis_viva_perigee_state() {
        let a = ApsidesConfig {
            perigee_alt_km: 500.0,
            apogee_alt_km: 600.0,
            inc_deg: 28.5,
            raan_deg: 10.0,
            argp_deg: 20.0,
            ta_deg: 0.0,
            mean: false,
        };
        let (r, v) = apsides_state(&a).unwrap();
        let rp = R_EARTH_KM + 500.0;
        let sma = R_EARTH_KM + 550.0;
        assert!((r.norm() - rp).abs() < 1e-6, "{}", r.norm());
        let speed = (MU_EARTH_KM3S2 * (2.0 / rp - 1.0 / sma)).sqrt();
        assert!((v.norm() - speed).abs() < 1e-9, "{} {speed}", v.norm());
        let h = r.cross(&v);
        assert!((h.z / h.norm() - 28.5f64.to_radians().cos()).abs() < 1e-12);
        assert!(r.dot(&v).abs() < 1e-6);
    }
}
