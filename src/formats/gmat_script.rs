//! Export of a planned burn campaign as a GMAT script (R2026a syntax), so a reviewer
//! can re-fly the plan in the tool the Fermi flight dynamics team uses.
//!
//! The script follows the conventions of the GMAT R2026a runs that produced the
//! project's reference numbers (`/work/shared/peers/gmat/scripts/`,
//! `burn_10jets_dry4002.5.script` and `e_full_jr.script`):
//!
//! - `Spacecraft`: `UTCGregorian` epoch, `EarthMJ2000Eq` Cartesian state, `DryMass`,
//!   `Cd`, `Cr`, `DragArea`, `SRPArea`, one `ChemicalTank`, the thrusters.
//! - `ChemicalTank`: `FuelMass`, `Pressure`, `Temperature`, `RefTemperature`,
//!   `Volume`, `FuelDensity`, `PressureModel` (`BlowDown` or `PressureRegulated`).
//! - `ChemicalThruster` x N jets: `C1..C16`, `K1..K16`, `ThrustScaleFactor`,
//!   `DutyCycle`, `GravitationalAccel`, local `VNB` axes with `ThrustDirection1 = 1`
//!   (posigrade set `T1..TN`, finite burn `FB`) or `-1` (retrograde set `R1..RN`,
//!   finite burn `FBR`). GMAT fixes a thruster's direction on the thruster, so a
//!   campaign with both signs gets both sets, drawing on the same tank.
//! - `ForceModel`: spherical-harmonic gravity from a `.cof` file, point masses,
//!   spherical SRP with a flux, Jacchia-Roberts (or MSISE90) drag with constant
//!   flux or a CSSI space-weather file, no relativity, `RSSStep` error control.
//! - `Propagator`: `PrinceDormand78`.
//! - Mission sequence: `Propagate` to each burn start, `BeginFiniteBurn`,
//!   `Propagate` for the burn duration, `EndFiniteBurn`, then `Propagate` to the
//!   end epoch. Each leg stops on `Sat.ElapsedSecs` (measured from the start of
//!   that `Propagate`), computed exactly from the epochs; a comment gives the UTC
//!   epoch each leg ends at. A `ReportFile` gets one row at the start, at each
//!   burn start and end, and at the end: UTC epoch (Gregorian and
//!   modified Julian), EME2000 Cartesian state, SMA, ECC, total mass, fuel mass
//!   and tank pressure.
//!
//! Checked in GMAT: the export of [`GmatScenario::appendix_a_finite_burn`], run with
//! gmatpy 0.2.1 (GMAT R2026a engine, its `EGM96.cof`), reproduced every row of
//! `/work/shared/reference/gmat_appendix_a_finite_burn.csv` to the CSV's printed
//! precision: position within 5e-10 km, velocity 4e-13 km/s, fuel used 24.025569042 kg,
//! pressure after the burn 1926.7396184 kPa (2.4 s of GMAT run time).

use std::fmt::Write as _;
use std::path::Path;

use hifitime::Epoch;
use nalgebra::Vector3;

use crate::formats::thrust_history::format_gmat_utc;
use crate::propulsion::thruster::COEFFICIENT_COUNT;
use crate::propulsion::{
    BurnType, PressureModel, PropulsionConfig, ScaleConvention, ThrusterConfig,
};
use crate::{ApsisError, Result};

const CONTEXT: &str = "GMAT script export";

/// Spacecraft of the scenario.
#[derive(Debug, Clone, PartialEq)]
pub struct GmatSpacecraft {
    /// Initial epoch (written as `UTCGregorian`).
    pub epoch: Epoch,
    /// EME2000 (`EarthMJ2000Eq`) position, km.
    pub position_km: Vector3<f64>,
    /// EME2000 velocity, km/s.
    pub velocity_kms: Vector3<f64>,
    /// `DryMass`, kg (total mass = dry + tank fuel).
    pub dry_mass_kg: f64,
    /// `Cd`.
    pub cd: f64,
    /// `Cr`.
    pub cr: f64,
    /// `DragArea`, m^2.
    pub drag_area_m2: f64,
    /// `SRPArea`, m^2.
    pub srp_area_m2: f64,
}

/// Atmosphere model of the drag force.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum GmatAtmosphere {
    /// `JacchiaRoberts` (the paper's model).
    JacchiaRoberts,
    /// `MSISE90`.
    Msise90,
}

/// Drag settings.
#[derive(Debug, Clone, PartialEq)]
pub struct GmatDrag {
    /// Atmosphere model.
    pub atmosphere: GmatAtmosphere,
    /// CSSI space-weather file for the historic source (`CSSISpaceWeatherFile`);
    /// `None` for GMAT's `ConstantFluxAndGeoMag`.
    pub cssi_file: Option<String>,
    /// `F107`, solar flux units: the constant flux (historic source when no file,
    /// and always the predicted source).
    pub f107: f64,
    /// `F107A`, solar flux units (81-day mean).
    pub f107a: f64,
    /// `MagneticIndex` (Kp, 0 to 9).
    pub kp: f64,
}

/// Force model settings.
#[derive(Debug, Clone, PartialEq)]
pub struct GmatForceModel {
    /// Path of the gravity potential file (`.cof`, e.g. GMAT's `EGM96.cof`).
    pub potential_file: String,
    /// Gravity degree.
    pub degree: u32,
    /// Gravity order (<= degree).
    pub order: u32,
    /// Sun point mass.
    pub sun: bool,
    /// Moon (`Luna`) point mass.
    pub moon: bool,
    /// Solar radiation pressure flux at 1 AU, W/m^2 (`None`: SRP off).
    pub srp_flux_w_m2: Option<f64>,
    /// Drag (`None`: no drag).
    pub drag: Option<GmatDrag>,
}

/// Propagator settings (`PrinceDormand78`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GmatPropagator {
    /// `Accuracy` (relative error per step).
    pub accuracy: f64,
    /// `InitialStepSize`, s.
    pub initial_step_s: f64,
    /// `MinStep`, s.
    pub min_step_s: f64,
    /// `MaxStep`, s.
    pub max_step_s: f64,
    /// `MaxStepAttempts`.
    pub max_step_attempts: u32,
}

impl Default for GmatPropagator {
    /// The reference runs' settings: accuracy 1e-12, first step 60 s, steps
    /// 0.001 to 300 s, 50 attempts.
    fn default() -> Self {
        Self {
            accuracy: 1e-12,
            initial_step_s: 60.0,
            min_step_s: 0.001,
            max_step_s: 300.0,
            max_step_attempts: 50,
        }
    }
}

/// Sign of a burn along the velocity (VNB V axis).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum BurnSign {
    /// Along +V (`ThrustDirection1 = 1`): apoapsis or periapsis raise.
    Posigrade,
    /// Along -V (`ThrustDirection1 = -1`): apoapsis or periapsis lowering.
    Retrograde,
}

impl From<BurnType> for BurnSign {
    fn from(t: BurnType) -> Self {
        match t {
            BurnType::ApoapsisRaise | BurnType::PeriapsisRaise => Self::Posigrade,
            BurnType::ApoapsisLower | BurnType::PeriapsisLower => Self::Retrograde,
        }
    }
}

/// One planned burn.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GmatBurn {
    /// Ignition epoch.
    pub start: Epoch,
    /// Duration, s (> 0).
    pub duration_s: f64,
    /// Along +V or -V.
    pub sign: BurnSign,
}

/// A whole campaign to export.
#[derive(Debug, Clone, PartialEq)]
pub struct GmatScenario {
    /// Spacecraft and initial state.
    pub spacecraft: GmatSpacecraft,
    /// Tank and thrusters (GMAT polynomial thrusters, GMAT scale convention).
    pub propulsion: PropulsionConfig,
    /// Force model.
    pub force_model: GmatForceModel,
    /// Integrator.
    pub propagator: GmatPropagator,
    /// Burns in time order, not overlapping, inside the span.
    pub burns: Vec<GmatBurn>,
    /// End of the propagation.
    pub end_epoch: Epoch,
    /// Path GMAT writes its report to.
    pub report_file: String,
    /// Report columns after the standard ones (e.g. `Sat.BrouwerShortSMA`).
    pub extra_report_columns: Vec<String>,
    /// Comment lines written after the title (without the leading `%`).
    pub comments: Vec<String>,
}

impl GmatScenario {
    /// The paper's Appendix A finite-burn case as flown in the GMAT reference
    /// (`/work/shared/reference/README.md`): state at 07 Aug 2022 04:36:09 UTC, one
    /// 197.4 s posigrade burn of ten 26.4 N / 221.11 s jets at 05:11:09, full force
    /// model (EGM96 70x70, Sun, Moon, SRP 1370.052 W/m^2, Jacchia-Roberts at
    /// 150/150/Kp 3), to 08 Aug 2022 11:21:30.809 UTC.
    pub fn appendix_a_finite_burn(potential_file: &str, report_file: &str) -> Self {
        Self {
            spacecraft: GmatSpacecraft {
                epoch: Epoch::from_gregorian_utc(2022, 8, 7, 4, 36, 9, 0),
                position_km: Vector3::new(-1368.95, -6097.89, 2910.01),
                velocity_kms: Vector3::new(7.46047, -1.35143, 0.685633),
                dry_mass_kg: 4002.5,
                cd: 2.1,
                cr: 0.75,
                drag_area_m2: 14.18,
                srp_area_m2: 14.18,
            },
            propulsion: PropulsionConfig::fermi_gmat_reference(1260.0),
            force_model: GmatForceModel {
                potential_file: potential_file.into(),
                degree: 70,
                order: 70,
                sun: true,
                moon: true,
                srp_flux_w_m2: Some(1370.052),
                drag: Some(GmatDrag {
                    atmosphere: GmatAtmosphere::JacchiaRoberts,
                    cssi_file: None,
                    f107: 150.0,
                    f107a: 150.0,
                    kp: 3.0,
                }),
            },
            propagator: GmatPropagator::default(),
            burns: vec![GmatBurn {
                start: Epoch::from_gregorian_utc(2022, 8, 7, 5, 11, 9, 0),
                duration_s: 197.4,
                sign: BurnSign::Posigrade,
            }],
            end_epoch: Epoch::from_gregorian_utc(2022, 8, 8, 11, 21, 30, 809_000_000),
            report_file: report_file.into(),
            extra_report_columns: Vec::new(),
            comments: Vec::new(),
        }
    }

    /// The script text.
    pub fn render(&self) -> Result<String> {
        self.validate()?;
        let mut s = String::new();
        let _ = writeln!(s, "%% apsis: planned campaign exported for GMAT R2026a.");
        let _ = writeln!(
            s,
            "%% {} burn(s) from {} UTC to {} UTC.",
            self.burns.len(),
            format_gmat_utc(self.spacecraft.epoch),
            format_gmat_utc(self.end_epoch)
        );
        for c in &self.comments {
            let _ = writeln!(s, "% {c}");
        }
        let signs = self.signs_used();
        self.render_spacecraft(&mut s, &signs);
        self.render_tank(&mut s);
        for sign in &signs {
            self.render_thrusters(&mut s, *sign)?;
        }
        self.render_force_model(&mut s);
        self.render_propagator(&mut s);
        self.render_report_file(&mut s);
        self.render_mission(&mut s);
        Ok(s)
    }

    /// Write the script atomically (see [`crate::files::atomic`]).
    pub fn write(&self, path: &Path) -> Result<()> {
        crate::files::atomic::write_atomic_str(path, &self.render()?)
    }

    fn signs_used(&self) -> Vec<BurnSign> {
        let mut signs = Vec::new();
        for sign in [BurnSign::Posigrade, BurnSign::Retrograde] {
            if self.burns.iter().any(|b| b.sign == sign) {
                signs.push(sign);
            }
        }
        signs
    }

    /// Check everything GMAT cannot represent or would refuse.
    pub fn validate(&self) -> Result<()> {
        let sc = &self.spacecraft;
        let state = sc.position_km.iter().chain(sc.velocity_kms.iter());
        if !state.clone().all(|v| v.is_finite()) {
            return Err(ApsisError::invalid(
                CONTEXT,
                "spacecraft.state",
                format!("{state:?}"),
                "must be finite",
            ));
        }
        for (field, v) in [
            ("spacecraft.dry_mass_kg", sc.dry_mass_kg),
            ("spacecraft.cd", sc.cd),
            ("spacecraft.cr", sc.cr),
            ("spacecraft.drag_area_m2", sc.drag_area_m2),
            ("spacecraft.srp_area_m2", sc.srp_area_m2),
        ] {
            non_negative(field, v)?;
        }
        self.propulsion.validate()?;
        if let ThrusterConfig::Tabulated { .. } = self.propulsion.thruster {
            return Err(ApsisError::invalid(
                CONTEXT,
                "propulsion.thruster.model",
                "tabulated",
                "GMAT's ChemicalThruster takes C1..C16/K1..K16 polynomials only",
            ));
        }
        if self.propulsion.convention != ScaleConvention::Gmat {
            return Err(ApsisError::invalid(
                CONTEXT,
                "propulsion.convention",
                "scale_both",
                "GMAT scales the thrust but not the mass flow by ThrustScaleFactor",
            ));
        }
        self.validate_force_model()?;
        self.validate_burns()?;
        for (i, c) in self.extra_report_columns.iter().enumerate() {
            if c.is_empty()
                || !c
                    .chars()
                    .all(|ch| ch.is_ascii_alphanumeric() || ch == '.' || ch == '_')
            {
                return Err(ApsisError::invalid(
                    CONTEXT,
                    format!("extra_report_columns[{i}]"),
                    format!("{c:?}"),
                    "must be a GMAT parameter name (letters, digits, `.`, `_`)",
                ));
            }
        }
        for (i, c) in self.comments.iter().enumerate() {
            if c.contains(['\n', '\r']) {
                return Err(ApsisError::invalid(
                    CONTEXT,
                    format!("comments[{i}]"),
                    format!("{c:?}"),
                    "must be one line",
                ));
            }
        }
        quoted("report_file", &self.report_file)
    }

    fn validate_force_model(&self) -> Result<()> {
        let fm = &self.force_model;
        quoted("force_model.potential_file", &fm.potential_file)?;
        if fm.order > fm.degree {
            return Err(ApsisError::invalid(
                CONTEXT,
                "force_model.order",
                fm.order,
                "must be <= degree",
            ));
        }
        if let Some(flux) = fm.srp_flux_w_m2 {
            positive("force_model.srp_flux_w_m2", flux)?;
        }
        if let Some(d) = &fm.drag {
            positive("force_model.drag.f107", d.f107)?;
            positive("force_model.drag.f107a", d.f107a)?;
            if !(0.0..=9.0).contains(&d.kp) {
                return Err(ApsisError::invalid(
                    CONTEXT,
                    "force_model.drag.kp",
                    d.kp,
                    "must be in [0, 9]",
                ));
            }
            if let Some(file) = &d.cssi_file {
                quoted("force_model.drag.cssi_file", file)?;
            }
        }
        let p = &self.propagator;
        for (field, v) in [
            ("propagator.accuracy", p.accuracy),
            ("propagator.initial_step_s", p.initial_step_s),
            ("propagator.min_step_s", p.min_step_s),
            ("propagator.max_step_s", p.max_step_s),
        ] {
            positive(field, v)?;
        }
        if p.min_step_s > p.max_step_s {
            return Err(ApsisError::invalid(
                CONTEXT,
                "propagator.min_step_s",
                p.min_step_s,
                "must be <= max_step_s",
            ));
        }
        Ok(())
    }

    fn validate_burns(&self) -> Result<()> {
        let mut previous_end = self.spacecraft.epoch;
        for (i, b) in self.burns.iter().enumerate() {
            positive(&format!("burns[{i}].duration_s"), b.duration_s)?;
            if b.start < previous_end {
                return Err(ApsisError::invalid(
                    CONTEXT,
                    format!("burns[{i}].start"),
                    format_gmat_utc(b.start),
                    "burns must start after the initial epoch and after the previous burn ends",
                ));
            }
            previous_end = b.start + hifitime::Duration::from_seconds(b.duration_s);
        }
        if self.end_epoch < previous_end {
            return Err(ApsisError::invalid(
                CONTEXT,
                "end_epoch",
                format_gmat_utc(self.end_epoch),
                "must not be before the initial epoch or the end of the last burn",
            ));
        }
        Ok(())
    }

    fn render_spacecraft(&self, s: &mut String, signs: &[BurnSign]) {
        let sc = &self.spacecraft;
        let _ = writeln!(s, "Create Spacecraft Sat;");
        let _ = writeln!(s, "Sat.DateFormat = UTCGregorian;");
        let _ = writeln!(s, "Sat.Epoch = '{}';", format_gmat_utc(sc.epoch));
        let _ = writeln!(s, "Sat.CoordinateSystem = EarthMJ2000Eq;");
        let _ = writeln!(s, "Sat.DisplayStateType = Cartesian;");
        let names = ["X", "Y", "Z", "VX", "VY", "VZ"];
        for (name, v) in names
            .iter()
            .zip(sc.position_km.iter().chain(sc.velocity_kms.iter()))
        {
            let _ = writeln!(s, "Sat.{name} = {};", number(*v));
        }
        let _ = writeln!(s, "Sat.DryMass = {};", number(sc.dry_mass_kg));
        let _ = writeln!(s, "Sat.Cd = {};", number(sc.cd));
        let _ = writeln!(s, "Sat.DragArea = {};", number(sc.drag_area_m2));
        let _ = writeln!(s, "Sat.Cr = {};", number(sc.cr));
        let _ = writeln!(s, "Sat.SRPArea = {};", number(sc.srp_area_m2));
        let _ = writeln!(s, "Sat.Tanks = {{FuelTank1}};");
        if !signs.is_empty() {
            let all: Vec<String> = signs
                .iter()
                .flat_map(|sign| self.thruster_names(*sign))
                .collect();
            let _ = writeln!(s, "Sat.Thrusters = {{{}}};", all.join(", "));
        }
    }

    fn render_tank(&self, s: &mut String) {
        let t = &self.propulsion.tank;
        let _ = writeln!(s, "Create ChemicalTank FuelTank1;");
        let _ = writeln!(s, "FuelTank1.AllowNegativeFuelMass = false;");
        let _ = writeln!(s, "FuelTank1.FuelMass = {};", number(t.fuel_mass_kg));
        let _ = writeln!(s, "FuelTank1.Pressure = {};", number(t.pressure_kpa));
        let _ = writeln!(s, "FuelTank1.Temperature = {};", number(t.temperature_c));
        let _ = writeln!(
            s,
            "FuelTank1.RefTemperature = {};",
            number(t.ref_temperature_c)
        );
        let _ = writeln!(s, "FuelTank1.Volume = {};", number(t.volume_m3));
        let _ = writeln!(
            s,
            "FuelTank1.FuelDensity = {};",
            number(t.fuel_density_kg_m3)
        );
        let model = match t.pressure_model {
            PressureModel::BlowDown => "BlowDown",
            PressureModel::PressureRegulated => "PressureRegulated",
        };
        let _ = writeln!(s, "FuelTank1.PressureModel = {model};");
    }

    fn thruster_names(&self, sign: BurnSign) -> Vec<String> {
        let prefix = match sign {
            BurnSign::Posigrade => "T",
            BurnSign::Retrograde => "R",
        };
        (1..=self.propulsion.jets_firing)
            .map(|i| format!("{prefix}{i}"))
            .collect()
    }

    fn render_thrusters(&self, s: &mut String, sign: BurnSign) -> Result<()> {
        let p = &self.propulsion;
        let ThrusterConfig::GmatPolynomial {
            thrust_coefficients,
            isp_coefficients,
        } = &p.thruster
        else {
            return Err(ApsisError::invalid(
                CONTEXT,
                "propulsion.thruster.model",
                "tabulated",
                "not a GMAT polynomial",
            ));
        };
        let direction = match sign {
            BurnSign::Posigrade => 1,
            BurnSign::Retrograde => -1,
        };
        let names = self.thruster_names(sign);
        for name in &names {
            let _ = writeln!(s, "Create ChemicalThruster {name};");
            let _ = writeln!(s, "{name}.CoordinateSystem = Local;");
            let _ = writeln!(s, "{name}.Origin = Earth;");
            let _ = writeln!(s, "{name}.Axes = VNB;");
            let _ = writeln!(s, "{name}.ThrustDirection1 = {direction};");
            let _ = writeln!(s, "{name}.ThrustDirection2 = 0;");
            let _ = writeln!(s, "{name}.ThrustDirection3 = 0;");
            let _ = writeln!(s, "{name}.DutyCycle = {};", number(p.duty_cycle));
            let _ = writeln!(
                s,
                "{name}.ThrustScaleFactor = {};",
                number(p.thrust_scale_factor)
            );
            let _ = writeln!(s, "{name}.DecrementMass = true;");
            let _ = writeln!(s, "{name}.Tank = {{FuelTank1}};");
            let _ = writeln!(s, "{name}.MixRatio = [ 1 ];");
            let _ = writeln!(s, "{name}.GravitationalAccel = {};", number(p.g0_m_s2));
            for (letter, coefficients) in [("C", thrust_coefficients), ("K", isp_coefficients)] {
                for i in 0..COEFFICIENT_COUNT {
                    let c = coefficients.get(i).copied().unwrap_or(0.0);
                    let _ = writeln!(s, "{name}.{letter}{} = {};", i + 1, number(c));
                }
            }
        }
        let burn = finite_burn_name(sign);
        let _ = writeln!(s, "Create FiniteBurn {burn};");
        let _ = writeln!(s, "{burn}.Thrusters = {{{}}};", names.join(", "));
        Ok(())
    }

    fn render_force_model(&self, s: &mut String) {
        let fm = &self.force_model;
        let _ = writeln!(s, "Create ForceModel FM;");
        let _ = writeln!(s, "FM.CentralBody = Earth;");
        let _ = writeln!(s, "FM.PrimaryBodies = {{Earth}};");
        let _ = writeln!(s, "FM.GravityField.Earth.Degree = {};", fm.degree);
        let _ = writeln!(s, "FM.GravityField.Earth.Order = {};", fm.order);
        let _ = writeln!(
            s,
            "FM.GravityField.Earth.PotentialFile = '{}';",
            fm.potential_file
        );
        let _ = writeln!(s, "FM.GravityField.Earth.TideModel = 'None';");
        let bodies: Vec<&str> = [(fm.sun, "Sun"), (fm.moon, "Luna")]
            .into_iter()
            .filter_map(|(on, name)| on.then_some(name))
            .collect();
        let _ = writeln!(s, "FM.PointMasses = {{{}}};", bodies.join(", "));
        match fm.srp_flux_w_m2 {
            Some(flux) => {
                let _ = writeln!(s, "FM.SRP = On;");
                let _ = writeln!(s, "FM.SRP.Flux = {};", number(flux));
                let _ = writeln!(s, "FM.SRP.SRPModel = Spherical;");
                // GMAT's default 1 AU, km: the flux is scaled by (1 AU / r_sun)^2.
                let _ = writeln!(s, "FM.SRP.Nominal_Sun = 149597870.691;");
            }
            None => {
                let _ = writeln!(s, "FM.SRP = Off;");
            }
        }
        if let Some(d) = &fm.drag {
            let model = match d.atmosphere {
                GmatAtmosphere::JacchiaRoberts => "JacchiaRoberts",
                GmatAtmosphere::Msise90 => "MSISE90",
            };
            let _ = writeln!(s, "FM.Drag.AtmosphereModel = {model};");
            match &d.cssi_file {
                Some(file) => {
                    let _ = writeln!(s, "FM.Drag.HistoricWeatherSource = 'CSSISpaceWeatherFile';");
                    let _ = writeln!(s, "FM.Drag.CSSISpaceWeatherFile = '{file}';");
                }
                None => {
                    let _ = writeln!(
                        s,
                        "FM.Drag.HistoricWeatherSource = 'ConstantFluxAndGeoMag';"
                    );
                }
            }
            let _ = writeln!(
                s,
                "FM.Drag.PredictedWeatherSource = 'ConstantFluxAndGeoMag';"
            );
            let _ = writeln!(s, "FM.Drag.F107 = {};", number(d.f107));
            let _ = writeln!(s, "FM.Drag.F107A = {};", number(d.f107a));
            let _ = writeln!(s, "FM.Drag.MagneticIndex = {};", number(d.kp));
            let _ = writeln!(s, "FM.Drag.DragModel = 'Spherical';");
        }
        let _ = writeln!(s, "FM.RelativisticCorrection = Off;");
        let _ = writeln!(s, "FM.ErrorControl = RSSStep;");
    }

    fn render_propagator(&self, s: &mut String) {
        let p = &self.propagator;
        let _ = writeln!(s, "Create Propagator Prop;");
        let _ = writeln!(s, "Prop.FM = FM;");
        let _ = writeln!(s, "Prop.Type = PrinceDormand78;");
        let _ = writeln!(s, "Prop.InitialStepSize = {};", number(p.initial_step_s));
        let _ = writeln!(s, "Prop.Accuracy = {};", number(p.accuracy));
        let _ = writeln!(s, "Prop.MinStep = {};", number(p.min_step_s));
        let _ = writeln!(s, "Prop.MaxStep = {};", number(p.max_step_s));
        let _ = writeln!(s, "Prop.MaxStepAttempts = {};", p.max_step_attempts);
        let _ = writeln!(s, "Prop.StopIfAccuracyIsViolated = true;");
    }

    /// The report columns: [`REPORT_COLUMNS`] then the extra ones.
    pub fn report_columns(&self) -> Vec<String> {
        REPORT_COLUMNS
            .iter()
            .map(|c| c.to_string())
            .chain(self.extra_report_columns.iter().cloned())
            .collect()
    }

    fn render_report_file(&self, s: &mut String) {
        // GMAT repeats the header before every Report row, so the columns are
        // named here once instead.
        let columns = self.report_columns();
        let _ = writeln!(s, "% RF columns: {}", columns.join(", "));
        let _ = writeln!(s, "Create ReportFile RF;");
        let _ = writeln!(s, "RF.Filename = '{}';", self.report_file);
        let _ = writeln!(s, "RF.Precision = 17;");
        let _ = writeln!(s, "RF.WriteHeaders = false;");
        let _ = writeln!(s, "RF.FixedWidth = false;");
        let _ = writeln!(s, "RF.Delimiter = ',';");
        let _ = writeln!(s, "RF.LeftJustify = On;");
        let _ = writeln!(s, "RF.ZeroFill = Off;");
        let _ = writeln!(s, "RF.WriteReport = true;");
        let _ = writeln!(s, "RF.Add = {{{}}};", columns.join(", "));
    }

    fn render_mission(&self, s: &mut String) {
        let report = format!("Report RF {};", self.report_columns().join(" "));
        let _ = writeln!(s, "BeginMissionSequence;");
        // Rows come only from the Report commands, not from every step.
        let _ = writeln!(s, "Toggle RF Off;");
        let _ = writeln!(s, "{report}");
        let mut now = self.spacecraft.epoch;
        for (i, b) in self.burns.iter().enumerate() {
            let burn = finite_burn_name(b.sign);
            if b.start > now {
                propagate_to(s, now, b.start, &format!("burn {} ignition", i + 1));
                let _ = writeln!(s, "{report}");
            }
            let end = b.start + hifitime::Duration::from_seconds(b.duration_s);
            let _ = writeln!(s, "BeginFiniteBurn {burn}(Sat);");
            let _ = writeln!(
                s,
                "Propagate Prop(Sat) {{Sat.ElapsedSecs = {}}};",
                number(b.duration_s)
            );
            let _ = writeln!(s, "EndFiniteBurn {burn}(Sat);");
            let _ = writeln!(
                s,
                "% burn {} cut-off at {} UTC",
                i + 1,
                format_gmat_utc(end)
            );
            let _ = writeln!(s, "{report}");
            now = end;
        }
        if self.end_epoch > now {
            propagate_to(s, now, self.end_epoch, "end");
            let _ = writeln!(s, "{report}");
        }
    }
}

/// The report columns: UTC epoch, EME2000 state, SMA, ECC, masses, pressure.
pub const REPORT_COLUMNS: [&str; 14] = [
    "Sat.UTCGregorian",
    "Sat.UTCModJulian",
    "Sat.EarthMJ2000Eq.X",
    "Sat.EarthMJ2000Eq.Y",
    "Sat.EarthMJ2000Eq.Z",
    "Sat.EarthMJ2000Eq.VX",
    "Sat.EarthMJ2000Eq.VY",
    "Sat.EarthMJ2000Eq.VZ",
    "Sat.Earth.SMA",
    "Sat.Earth.ECC",
    "Sat.TotalMass",
    "Sat.FuelTank1.FuelMass",
    "Sat.FuelTank1.Pressure",
    "Sat.ElapsedSecs",
];

fn finite_burn_name(sign: BurnSign) -> &'static str {
    match sign {
        BurnSign::Posigrade => "FB",
        BurnSign::Retrograde => "FBR",
    }
}

fn propagate_to(s: &mut String, from: Epoch, to: Epoch, what: &str) {
    let _ = writeln!(s, "% coast to {what} at {} UTC", format_gmat_utc(to));
    let _ = writeln!(
        s,
        "Propagate Prop(Sat) {{Sat.ElapsedSecs = {}}};",
        number((to - from).to_seconds())
    );
}

/// GMAT number text: shortest round-trip form, exponent form when very small or
/// large.
fn number(x: f64) -> String {
    let magnitude = x.abs();
    if x == 0.0 || (1e-4..1e15).contains(&magnitude) {
        format!("{x}")
    } else {
        format!("{x:e}")
    }
}

fn positive(field: &str, v: f64) -> Result<()> {
    if v.is_finite() && v > 0.0 {
        Ok(())
    } else {
        Err(ApsisError::invalid(
            CONTEXT,
            field,
            v,
            "must be finite and > 0",
        ))
    }
}

fn non_negative(field: &str, v: f64) -> Result<()> {
    if v.is_finite() && v >= 0.0 {
        Ok(())
    } else {
        Err(ApsisError::invalid(
            CONTEXT,
            field,
            v,
            "must be finite and >= 0",
        ))
    }
}

/// A value GMAT reads between single quotes.
fn quoted(field: &str, v: &str) -> Result<()> {
    if v.is_empty() || v.contains(['\'', '\n', '\r']) {
        return Err(ApsisError::invalid(
            CONTEXT,
            field,
            format!("{v:?}"),
            "must be non-empty, one line, without `'`",
        ));
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::collections::HashMap;

    /// Key settings of the GMAT R2026a script that produced the reference finite
    /// burn, copied from /work/shared/peers/gmat/scripts/burn_10jets_dry4002.5.script
    /// (thruster lines shown for T1 and T10; the others are identical).
    const PEER_SETTINGS: &str = "\
Sat.DateFormat = UTCGregorian;
Sat.Epoch = '07 Aug 2022 04:36:09.000';
Sat.CoordinateSystem = EarthMJ2000Eq;
Sat.DisplayStateType = Cartesian;
Sat.X = -1368.95;
Sat.Y = -6097.89;
Sat.Z = 2910.01;
Sat.VX = 7.46047;
Sat.VY = -1.35143;
Sat.VZ = 0.685633;
Sat.DryMass = 4002.5;
Sat.Cd = 2.1;
Sat.DragArea = 14.18;
Sat.Cr = 0.75;
Sat.SRPArea = 14.18;
Sat.Tanks = {FuelTank1};
Sat.Thrusters = {T1, T2, T3, T4, T5, T6, T7, T8, T9, T10};
FuelTank1.AllowNegativeFuelMass = false;
FuelTank1.FuelMass = 353.5;
FuelTank1.Pressure = 2005;
FuelTank1.Temperature = 20;
FuelTank1.RefTemperature = 20;
FuelTank1.Volume = 0.75;
FuelTank1.FuelDensity = 1260;
FuelTank1.PressureModel = BlowDown;
T1.CoordinateSystem = Local;
T1.Origin = Earth;
T1.Axes = VNB;
T1.ThrustDirection1 = 1;
T1.ThrustDirection2 = 0;
T1.ThrustDirection3 = 0;
T1.DutyCycle = 1;
T1.ThrustScaleFactor = 0.928;
T1.DecrementMass = true;
T1.Tank = {FuelTank1};
T1.MixRatio = [ 1 ];
T1.GravitationalAccel = 9.81;
T1.C1 = 26.4;
T1.C2 = 0;
T1.C16 = 0;
T1.K1 = 221.11;
T1.K2 = 0;
T1.K16 = 0;
T10.ThrustDirection1 = 1;
T10.ThrustScaleFactor = 0.928;
T10.C1 = 26.4;
T10.K1 = 221.11;
FB.Thrusters = {T1, T2, T3, T4, T5, T6, T7, T8, T9, T10};
FM.CentralBody = Earth;
FM.PrimaryBodies = {Earth};
FM.GravityField.Earth.Degree = 70;
FM.GravityField.Earth.Order = 70;
FM.GravityField.Earth.TideModel = 'None';
FM.PointMasses = {Sun, Luna};
FM.SRP = On;
FM.SRP.Flux = 1370.052;
FM.SRP.SRPModel = Spherical;
FM.SRP.Nominal_Sun = 149597870.691;
FM.Drag.AtmosphereModel = JacchiaRoberts;
FM.Drag.HistoricWeatherSource = 'ConstantFluxAndGeoMag';
FM.Drag.PredictedWeatherSource = 'ConstantFluxAndGeoMag';
FM.Drag.F107 = 150.0;
FM.Drag.F107A = 150.0;
FM.Drag.MagneticIndex = 3.0;
FM.Drag.DragModel = 'Spherical';
FM.RelativisticCorrection = Off;
FM.ErrorControl = RSSStep;
Prop.FM = FM;
Prop.Type = PrinceDormand78;
Prop.InitialStepSize = 60;
Prop.Accuracy = 1e-12;
Prop.MinStep = 0.001;
Prop.MaxStep = 300.0;
Prop.MaxStepAttempts = 50;
Prop.StopIfAccuracyIsViolated = true;
";

    /// The peer's mission sequence, without its Report lines (same file).
    const PEER_MISSION: &str = "\
BeginMissionSequence;
Toggle RF Off;
Propagate Prop(Sat) {Sat.ElapsedSecs = 2100.0};
BeginFiniteBurn FB(Sat);
Propagate Prop(Sat) {Sat.ElapsedSecs = 197.4};
EndFiniteBurn FB(Sat);
Propagate Prop(Sat) {Sat.ElapsedSecs = 108424.409};
";

    fn assignments(script: &str) -> HashMap<String, String> {
        script
            .lines()
            .filter_map(|l| l.strip_suffix(';'))
            .filter_map(|l| l.split_once(" = "))
            .map(|(k, v)| (k.trim().to_string(), v.trim().to_string()))
            .collect()
    }

    /// Two GMAT right-hand sides agree: as numbers when both are numbers (the
    /// peer wrote Python reprs such as `150.0`, we write `150`), else as text.
    fn same_value(a: &str, b: &str) -> bool {
        match (a.parse::<f64>(), b.parse::<f64>()) {
            (Ok(x), Ok(y)) => x == y,
            _ => a == b,
        }
    }

    fn scenario() -> GmatScenario {
        GmatScenario::appendix_a_finite_burn(
            "/data/gravity/earth/EGM96.cof",
            "/tmp/apsis_appendix_a.txt",
        )
    }

    #[test]
    fn appendix_a_export_matches_the_peer_script_settings() {
        let ours = assignments(&scenario().render().unwrap());
        for (key, peer) in assignments(PEER_SETTINGS) {
            let mine = ours
                .get(&key)
                .unwrap_or_else(|| panic!("{key} missing from the export"));
            assert!(
                same_value(mine, &peer),
                "{key}: ours `{mine}`, peer `{peer}`"
            );
        }
        assert_eq!(
            ours["FM.GravityField.Earth.PotentialFile"],
            "'/data/gravity/earth/EGM96.cof'"
        );
    }

    #[test]
    fn appendix_a_mission_sequence_matches_the_peer_script() {
        let text = scenario().render().unwrap();
        let commands = |t: &str| -> Vec<String> {
            t.lines()
                .map(str::trim)
                .filter(|l| !l.is_empty() && !l.starts_with('%') && !l.starts_with("Report "))
                .skip_while(|l| *l != "BeginMissionSequence;")
                .map(String::from)
                .collect()
        };
        let ours = commands(&text);
        let peer = commands(PEER_MISSION);
        assert_eq!(ours.len(), peer.len(), "{ours:#?}");
        for (mine, theirs) in ours.iter().zip(&peer) {
            // Compare the stop values numerically (2100 against 2100.0).
            let value = |l: &str| {
                l.split(" = ")
                    .nth(1)
                    .map(|v| v.trim_end_matches("};").to_string())
            };
            match (value(mine), value(theirs)) {
                (Some(a), Some(b)) => assert!(same_value(&a, &b), "{mine} / {theirs}"),
                _ => assert_eq!(mine, theirs),
            }
        }
        // The legs add up to the paper's target epoch: 2100 + 197.4 + 108424.409 s
        // = 110721.809 s from 04:36:09 to 08 Aug 2022 11:21:30.809 UTC.
        assert_eq!(text.matches("Report RF").count(), 4);
    }

    #[test]
    fn retrograde_burns_get_their_own_thrusters() {
        let mut sc = scenario();
        let start = sc.burns[0].start + hifitime::Duration::from_seconds(3000.0);
        sc.burns.push(GmatBurn {
            start,
            duration_s: 10.0,
            sign: BurnSign::Retrograde,
        });
        let text = sc.render().unwrap();
        let a = assignments(&text);
        assert_eq!(a["R1.ThrustDirection1"], "-1");
        assert_eq!(a["T1.ThrustDirection1"], "1");
        assert!(a["Sat.Thrusters"].contains("T10, R1"));
        assert_eq!(
            a["FBR.Thrusters"],
            "{R1, R2, R3, R4, R5, R6, R7, R8, R9, R10}"
        );
        assert!(text.contains("BeginFiniteBurn FBR(Sat);"));
        // Coast between the burns: 3000 - 197.4 s.
        assert!(text.contains("Propagate Prop(Sat) {Sat.ElapsedSecs = 2802.6};"));
    }

    #[test]
    fn cssi_drag_is_written_with_its_file() {
        let mut sc = scenario();
        if let Some(d) = sc.force_model.drag.as_mut() {
            d.cssi_file = Some("/data/SpaceWeather-All-v1.2.txt".into());
        }
        let a = assignments(&sc.render().unwrap());
        assert_eq!(a["FM.Drag.HistoricWeatherSource"], "'CSSISpaceWeatherFile'");
        assert_eq!(
            a["FM.Drag.CSSISpaceWeatherFile"],
            "'/data/SpaceWeather-All-v1.2.txt'"
        );
    }

    #[test]
    fn unrepresentable_scenarios_are_refused() {
        let mut sc = scenario();
        sc.burns[0].start = sc.spacecraft.epoch - hifitime::Duration::from_seconds(1.0);
        assert!(sc.render().is_err(), "burn before the initial epoch");
        let mut sc = scenario();
        sc.end_epoch = sc.burns[0].start;
        assert!(sc.render().is_err(), "end before the burn ends");
        let mut sc = scenario();
        sc.report_file = "it's.txt".into();
        assert!(sc.render().is_err(), "quote in a path");
        let mut sc = scenario();
        sc.propulsion.convention = ScaleConvention::ScaleBoth;
        assert!(sc.render().is_err(), "scale convention GMAT lacks");
        let mut sc = scenario();
        sc.spacecraft.position_km.x = f64::NAN;
        assert!(sc.render().is_err(), "NaN state");
        let mut sc = scenario();
        sc.force_model.order = 71;
        assert!(sc.render().is_err(), "order above degree");
    }
}
