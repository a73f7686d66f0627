//! Issue 28, items 1-7: the bugs a new user met in the first week, each re-run
//! here with its command, exit code and message, through the real binary in a
//! temporary folder.

mod common;

use std::path::Path;

use common::{apsis, stderr, write_problem};

/// Table 2's problem with another name and the start orbit moved to `start_km`
/// (mean perigee = apogee), the burns unchanged: from 563 x 563 km, burn 3 is a PR
/// to 526 km, below the orbit it starts from.
fn table2_from(start_km: f64, name: &str) -> String {
    let text = std::fs::read_to_string(common::problem("fermi-2022-table2.toml")).unwrap();
    let text = text
        .replace("name = \"fermi-2022-table2\"", &format!("name = \"{name}\""))
        .replace("perigee_alt_km = 506.0\napogee_alt_km = 526.0", &format!("perigee_alt_km = {start_km}\napogee_alt_km = {start_km}"));
    assert!(text.contains(&format!("perigee_alt_km = {start_km}")));
    text
}

fn files_in(dir: &Path) -> usize {
    std::fs::read_dir(dir).map(|d| d.count()).unwrap_or(0)
}

/// Item 1: a burn whose goal lies the other way is refused before any burn is
/// flown, the same in evaluate, eol, optimize and the campaign Monte Carlo: exit 2,
/// naming `campaign.burns[2]`, its goal and the orbit it would start from, and
/// nothing written. On main, evaluate flew burn 3 for 1363 s the wrong way and
/// exited 2 naming no key after writing 8 files, eol exited 1, optimize exited 2
/// after 31 s leaving 13 files.
#[test]
fn a_wrong_way_burn_is_refused_alike_by_every_command() {
    let dir = tempfile::tempdir().unwrap();
    let file = write_problem(dir.path(), "wrong-way.toml", &table2_from(563.0, "wrong-way"));
    for cmd in [&["evaluate"][..], &["eol"], &["optimize"], &["montecarlo", "--campaign"]] {
        let out = dir.path().join(format!("out-{}", cmd[0]));
        let mut args: Vec<&str> = cmd.to_vec();
        args.extend([file.to_str().unwrap(), "-o", out.to_str().unwrap()]);
        let o = apsis(dir.path(), &args);
        let err = stderr(&o);
        assert_eq!(o.status.code(), Some(2), "{cmd:?}: {err}");
        for want in ["wrong-way.toml", "campaign.burns[2].perigee_alt_km", "= 526", "PR", "cannot lower the perigee", "x 5", "nothing was flown"] {
            assert!(err.contains(want), "{cmd:?}: `{want}` missing from: {err}");
        }
        assert_eq!(files_in(&out), 0, "{cmd:?} wrote into {}", out.display());
    }
}

/// Item 3: a fixed-epoch burn after the end of the Earth-orientation data is refused
/// (exit 2) before any coast, naming the data's end; on main the run coasted for over
/// 550 s with no message.
#[test]
fn a_fixed_epoch_burn_past_the_data_is_refused() {
    let dir = tempfile::tempdir().unwrap();
    for (i, ignition) in ["2028-01-01T00:00:00 UTC", "2042-06-01T00:00:00 UTC"].iter().enumerate() {
        let text = format!(
            r#"{spacecraft}
dry_mass_kg = 4002.5

[initial_state]
epoch = "07 Aug 2022 04:36:09.000"
position_km = [-1368.95, -6097.89, 2910.01]
velocity_kms = [7.46047, -1.35143, 0.685633]

[force_model]
gravity = {{ degree = 8, order = 8 }}

[propulsion]
jets_firing = 10
[propulsion.tank]
fuel_mass_kg = 353.5
pressure_kpa = 2005.0
volume_m3 = 0.75
fuel_density_kg_m3 = 1004.0
[propulsion.thruster]
model = "gmat_polynomial"
thrust_coefficients = [26.4]
isp_coefficients = [221.11]

[campaign]
include_eol = false
band = {{ min_alt_km = 400.0, max_alt_km = 700.0 }}

[[campaign.burns]]
type = "AR"
ignition_epoch = "{ignition}"
duration_s = 10.0
"#,
            spacecraft = common::FERMI_SPACECRAFT_TOML
        );
        let file = write_problem(dir.path(), &format!("late{i}.toml"), &text);
        let out = dir.path().join(format!("late{i}"));
        let o = apsis(dir.path(), &["evaluate", file.to_str().unwrap(), "-o", out.to_str().unwrap()]);
        let err = stderr(&o);
        assert_eq!(o.status.code(), Some(2), "{ignition}: {err}");
        assert!(err.contains(&format!("late{i}.toml")), "{err}");
        assert!(err.contains("EOP") && err.contains("outside the coverage"), "{ignition}: the data's end is not named: {err}");
        assert!(err.contains("campaign.burns[0].ignition_epoch"), "{ignition}: the key is not named: {err}");
        assert_eq!(files_in(&out), 0);
    }
}
