//! Checkout periods, campaign windows and operational windows (issue 23, items 1-3).
//!
//! Cheap geometry and schedule tests: the least waits against the flown epochs of the
//! hand schedule and of the optimizer's seed, the lighting rule's edges against the
//! conical shadow model evaluated directly on an independent propagation, a no-burn
//! interval against its hand-written epochs, and bad keys refused with exit 2. The full
//! multi-day optimization is `#[ignore]`d (minutes; its numbers are in
//! `results/fermi-2022-checkout-days/`).

mod common;

use apsis::constants::{R_EARTH_KM, R_SUN_KM};
use apsis::dynamics::srp::conical_shadow_fraction;
use apsis::optimize::plan::seconds_between;
use apsis::optimize::windows::{self, Rules};
use apsis::schema::optimizer::Lighting;
use apsis::schema::problem::Problem;
use apsis::time::parse_epoch;
use hifitime::{Duration, Epoch};

use common::{apsis, problem, stderr, write_problem};

/// The least waits of `problems/fermi-2022-checkout-days.toml`, as written in it: a day
/// after each checkout burn, three days after burn 3, burns 4 and 5 consecutive.
const CHECKOUT_DAYS_WAITS_S: [f64; 4] = [86_400.0, 86_400.0, 259_200.0, 0.0];
/// An anomalistic period at 506-563 km is under 5,760 s (two-body: 5,690-5,760 s).
const LONGEST_PERIOD_S: f64 = 5_760.0;

/// Ignition of the next burn at or after the previous cut-off plus its least wait, and
/// before that plus one orbit plus half the burn (it takes the first apsis after the
/// wait): `gap_s` against `wait_s`, for a burn of `duration_s`.
fn assert_least_wait(label: &str, gap_s: f64, wait_s: f64, duration_s: f64) {
    assert!(
        gap_s >= wait_s - 1e-6,
        "{label}: {gap_s} s after, least {wait_s} s"
    );
    assert!(
        gap_s < wait_s + LONGEST_PERIOD_S + 0.5 * duration_s,
        "{label}: {gap_s} s after, more than one orbit beyond the least {wait_s} s"
    );
}

/// The hand schedule (`apsis evaluate`) honours each burn's `wait_after_s`.
#[test]
fn the_hand_schedule_waits_each_burns_checkout_period() {
    let p = Problem::from_file(&problem("fermi-2022-checkout-days.toml")).unwrap();
    let (report, _) = apsis::campaign::evaluate(&p).expect("the hand schedule flies");
    assert_eq!(report.burns.len(), 5);
    for k in 1..report.burns.len() {
        let (a, b) = (&report.burns[k - 1], &report.burns[k]);
        let gap_s = seconds_between(
            parse_epoch(&a.end_utc).unwrap(),
            parse_epoch(&b.start_utc).unwrap(),
        );
        assert_least_wait(&b.name, gap_s, CHECKOUT_DAYS_WAITS_S[k - 1], b.duration_s);
    }
}

/// The optimizer's seed places every burn in its least-wait revolution, and the
/// independent check of the flown plan reads the same waits off the flown epochs.
#[test]
fn the_seed_takes_the_least_wait_revolution_and_the_check_agrees() {
    let p = Problem::from_file(&problem("fermi-2022-checkout-days.toml")).unwrap();
    let setup = apsis::optimize::setup(&p).unwrap();
    let plan = setup.seed().unwrap();
    let rows = apsis::optimize::schedule::check(&setup, &plan).unwrap();
    assert_eq!(rows.len(), 5);
    for k in 1..plan.len() {
        let gap_s = seconds_between(plan.cutoff(k - 1), plan.ignition(k));
        assert_eq!(plan.slots[k - 1].wait_after_s, CHECKOUT_DAYS_WAITS_S[k - 1]);
        assert_least_wait(
            &plan.slots[k].name,
            gap_s,
            CHECKOUT_DAYS_WAITS_S[k - 1],
            plan.durations_s[k],
        );
        let flown = rows[k].wait_before_s.expect("a wait after the first burn");
        // The check's epochs are those of the scheduled burns (whole nanoseconds).
        assert!((flown - gap_s).abs() < 1e-6, "{flown} vs {gap_s}");
        assert_eq!(rows[k].wait_required_s, CHECKOUT_DAYS_WAITS_S[k - 1]);
    }
    assert!(rows.iter().all(|r| r.compliant), "{rows:?}");
}

/// A propagator and initial state of the bundled optimized problem, with `windows`
/// appended to its `[optimizer]` table.
fn optimized_with(windows_toml: &str) -> apsis::optimize::Setup {
    let path = problem("fermi-2022-optimized.toml");
    let text = std::fs::read_to_string(&path).unwrap();
    let dir = tempfile::tempdir().unwrap();
    let file = write_problem(
        dir.path(),
        "windows.toml",
        &format!("{text}\n{windows_toml}"),
    );
    let p = Problem::from_file(&file).unwrap();
    apsis::optimize::setup(&p).unwrap()
}

/// The lighting edges found from 10 s samples against the conical shadow function
/// evaluated directly (not through the rule's switching value) on a second propagation
/// to each edge: 0.05 s inside an allowed arc the rule holds, 0.05 s outside it does not.
/// The edges are interpolated linearly in the switching angle, whose second derivative
/// over a 10 s step moves the zero by about 0.015 s (n^2 / 8 x 100 s^2 over its rate n),
/// so 0.05 s is three times that.
#[test]
fn lighting_edges_match_the_shadow_model() {
    let setup = optimized_with("[optimizer.windows]\nlighting = \"sunlit\"\n");
    let prop = &setup.model.propagator;
    let x0 = setup.model.initial;
    let end = x0.epoch + Duration::from_seconds(2.0 * LONGEST_PERIOD_S);
    let samples = prop
        .propagate(&x0, end, &[], Some(windows::SEED_SAMPLE_STEP_S))
        .unwrap()
        .samples;
    let nu_at = |t: Epoch| {
        let s = apsis::orbit_measure::coast(prop, &x0, t).unwrap();
        let sun = apsis::bodies::sun_eme2000_km(t).unwrap();
        conical_shadow_fraction(&s.position_km, &sun, R_SUN_KM, R_EARTH_KM)
    };
    for lighting in [Lighting::Sunlit, Lighting::Eclipse] {
        let rules = Rules {
            lighting,
            ..(*setup.model.windows).clone()
        };
        let arcs = rules.allowed_intervals(&samples, x0.epoch, end).unwrap();
        assert!(
            arcs.len() >= 2,
            "{lighting:?}: two orbits have at least two arcs: {arcs:?}"
        );
        let allowed = |nu: f64| match lighting {
            Lighting::Sunlit => nu >= 1.0,
            _ => nu <= 0.0,
        };
        let d = Duration::from_seconds(0.05);
        let mut edges = 0;
        for a in &arcs {
            for (edge, inward) in [(a.start, true), (a.end, false)] {
                if edge == x0.epoch || edge == end {
                    continue; // the sampled span's own ends, not shadow edges
                }
                let (inside, outside) = if inward {
                    (edge + d, edge - d)
                } else {
                    (edge - d, edge + d)
                };
                assert!(allowed(nu_at(inside)), "{lighting:?} edge {edge}: inside");
                assert!(
                    !allowed(nu_at(outside)),
                    "{lighting:?} edge {edge}: outside"
                );
                edges += 1;
            }
        }
        assert!(edges >= 3, "{lighting:?}: {edges} edges checked");
        // Sunlit arcs are most of a LEO orbit, umbra arcs about a third (e.g. 35 %
        // at 526 km with the Sun 20 deg off the orbit plane): each kind holds its share.
        let total: f64 = arcs.iter().map(|a| a.length_s()).sum();
        let share = total / seconds_between(x0.epoch, end);
        match lighting {
            Lighting::Sunlit => assert!((0.5..0.8).contains(&share), "sunlit {share}"),
            _ => assert!((0.2..0.45).contains(&share), "umbra {share}"),
        }
    }
}

/// A no-burn interval over burn 3's natural apsis: the seed moves burn 3 out of it by
/// at least the margin, and the independent check finds the flown burn clear of the
/// hand-written epochs.
#[test]
fn a_no_burn_interval_moves_the_burn_out_of_it() {
    let free = optimized_with("");
    let natural = free.seed().unwrap();
    let centre = natural.centre(2);
    let (from, to) = (
        centre - Duration::from_seconds(900.0),
        centre + Duration::from_seconds(900.0),
    );
    let setup = optimized_with(&format!(
        "[optimizer.windows]\nno_burn_utc = [[\"{}\", \"{}\"]]\n",
        apsis::time::format_iso_utc(from),
        apsis::time::format_iso_utc(to)
    ));
    let plan = setup.seed().unwrap();
    let margin_s = setup.model.windows.margin_s;
    let clear_before = seconds_between(plan.cutoff(2), from);
    let clear_after = seconds_between(to, plan.ignition(2));
    assert!(
        clear_before >= margin_s - 1e-3 || clear_after >= margin_s - 1e-3,
        "burn 3 {}..{} against the interval {from}..{to}",
        plan.ignition(2),
        plan.cutoff(2)
    );
    let rows = apsis::optimize::schedule::check(&setup, &plan).unwrap();
    let c = rows[2].interval_clearance_s.unwrap();
    assert!(c >= margin_s - 1e-3, "clearance {c} s");
    assert!(rows.iter().all(|r| r.compliant), "{rows:?}");
    // The check itself flags the natural plan, which fires inside the interval.
    let rows = apsis::optimize::schedule::check(&setup, &natural).unwrap();
    assert!(rows[2].interval_clearance_s.unwrap() < 0.0 && !rows[2].compliant);
}

/// Bad schedule and window keys: exit 2, the key named, nothing written.
#[test]
fn bad_schedule_and_window_keys_are_refused_by_name() {
    let base = std::fs::read_to_string(problem("fermi-2022-checkout-days.toml")).unwrap();
    let cases: [(&str, &str, &str); 7] = [
        ("lighting = \"dusk\"", "[optimizer.windows]\nlighting = \"dusk\"\n", "dusk"),
        (
            "interval ending before it starts",
            "[optimizer.windows]\nno_burn_utc = [[\"2022-08-09T00:00:00 UTC\", \"2022-08-08T00:00:00 UTC\"]]\n",
            "optimizer.windows.no_burn_utc[0]",
        ),
        (
            "quiet period of negative hours",
            "[optimizer.windows]\nquiet_before = [{ epoch = \"2022-08-09T00:00:00 UTC\", hours = -2.0 }]\n",
            "optimizer.windows.quiet_before[0].hours",
        ),
        (
            "not an epoch",
            "[optimizer.windows]\nno_burn_utc = [[\"yesterday\", \"2022-08-08T00:00:00 UTC\"]]\n",
            "optimizer.windows.no_burn_utc[0]",
        ),
        ("margin", "[optimizer.windows]\nmargin_s = -1.0\n", "optimizer.windows.margin_s"),
        ("revolutions", "revolution_search = 9\n", "optimizer.schedule.revolution_search"),
        (
            "cut-off before the window opens",
            "last_cutoff_by = \"2022-08-06T00:00:00 UTC\"\n",
            "optimizer.schedule.last_cutoff_by",
        ),
    ];
    let dir = tempfile::tempdir().unwrap();
    let mut failures = Vec::new();
    for (name, edit, key) in cases {
        // Schedule keys go into the file's [optimizer.schedule]; window tables at the end.
        let text = if edit.starts_with('[') {
            format!("{base}\n{edit}")
        } else {
            base.replacen(
                "[optimizer.schedule]\n",
                &format!("[optimizer.schedule]\n{edit}"),
                1,
            )
        };
        let p = write_problem(dir.path(), "bad.toml", &text);
        let out = apsis(
            dir.path(),
            &["optimize", p.to_str().unwrap(), "--output", "out"],
        );
        let err = stderr(&out);
        if out.status.code() != Some(2)
            || !err.contains(key)
            || !err.contains("bad.toml")
            || dir.path().join("out").exists()
        {
            failures.push(format!("{name}: exit {:?}: {err}", out.status.code()));
        }
    }
    // A negative wait after a burn, in [[campaign.burns]].
    let text = base.replacen("wait_after_s = 86400.0", "wait_after_s = -5.0", 1);
    let p = write_problem(dir.path(), "bad.toml", &text);
    let out = apsis(
        dir.path(),
        &["evaluate", p.to_str().unwrap(), "--output", "out"],
    );
    let err = stderr(&out);
    if out.status.code() != Some(2) || !err.contains("campaign.burns[0].wait_after_s") {
        failures.push(format!("wait_after_s: exit {:?}: {err}", out.status.code()));
    }
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}

/// The whole checkout-days search (minutes: five days of full-model campaign per
/// evaluation, four alternatives): every alternative converges, the kept plan flies
/// every burn inside its rules as re-propagated.
#[test]
#[ignore = "minutes: the bundled results/fermi-2022-checkout-days run"]
fn checkout_days_search() {
    let p = Problem::from_file(&problem("fermi-2022-checkout-days.toml")).unwrap();
    let dir = tempfile::tempdir().unwrap();
    let r = apsis::optimize::run_optimize(&p, dir.path()).unwrap();
    let s = r.schedule.as_ref().expect("a schedule section");
    assert!(s.alternatives.len() >= 2, "{:?}", s.alternatives);
    assert!(s.compliant, "{:?}", s.compliance);
    assert_eq!(r.status, "converged", "{}", r.statement);
    assert!(
        s.alternatives.iter().all(|a| a.status == "converged"),
        "{:?}",
        s.alternatives
    );
}

/// The sunlit rule bites on the bundled problem: the unconstrained optimum
/// (`results/fermi-2022-optimized/plan.json`) fires a burn outside full sunlight, so the
/// `problems/fermi-2022-sunlit.toml` plan, which the check finds lit throughout, had to
/// move. (The check reads the plan's epochs only; the shadow function is evaluated on a
/// fresh propagation.)
#[test]
fn the_unconstrained_optimum_breaks_the_sunlit_rule() {
    let setup = optimized_with("[optimizer.windows]\nlighting = \"sunlit\"\n");
    let text =
        std::fs::read_to_string(common::root().join("results/fermi-2022-optimized/plan.json"))
            .unwrap();
    let plan: apsis::optimize::plan::Plan = serde_json::from_str(&text).unwrap();
    let rows = apsis::optimize::schedule::check(&setup, &plan).unwrap();
    // Burns 1, 2 and 5 fire in the umbra (shadow function 0 throughout).
    let dark: Vec<&str> = rows
        .iter()
        .filter(|r| r.lighting_ok == Some(false))
        .map(|r| r.name.as_str())
        .collect();
    assert!(!dark.is_empty(), "{rows:?}");
}

/// The revolution choice is discrete: passing over one revolution moves the burn's
/// reference apsis by one anomalistic period (within the minute the apsis drifts by
/// over an orbit of drag and J2; the period itself is about 5,700 s) and its revolution
/// number by exactly one, and the burns after it follow by their least waits.
#[test]
fn one_more_revolution_moves_the_burn_by_one_period() {
    let mut setup = optimized_with("");
    let natural = setup.seed().unwrap();
    setup.template.burns[2].extra_revolutions = 1;
    let later = setup.seed().unwrap();
    let (a, b) = (&natural.slots[2], &later.slots[2]);
    assert_eq!(b.revolution, a.revolution + 1);
    let moved_s = seconds_between(a.reference_apsis, b.reference_apsis);
    assert!(
        (moved_s - a.period_s).abs() < 60.0,
        "{moved_s} s vs period {}",
        a.period_s
    );
    // Burns 1 and 2 are untouched; burn 4 still follows burn 3 by its least wait.
    assert_eq!(natural.slots[..2], later.slots[..2]);
    assert!(seconds_between(later.cutoff(2), later.ignition(3)) >= b.wait_after_s);
}
