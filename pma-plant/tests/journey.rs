//! Whole journeys of the diesel reference with the plant's own simple command.

use pma_plant::reference_drive::ReferenceDrive;
use pma_plant::schedule::{BrakingStyle, Capability, DriveProfile, Timetable};
use pma_plant::{Driver, Track, Train, TrainCommand, TrainConfig, TrainMeasurements};

struct Outcome {
    train: Train,
    driver: Driver,
    timetable: Timetable,
    time_s: f64,
}

fn run(track: &str, preset: &str) -> Outcome {
    let track = Track::embedded(track).unwrap();
    let cfg = TrainConfig::preset(preset).unwrap();
    let conventional = Capability::from_config(&TrainConfig::preset("vt642-diesel").unwrap(), 0.0);
    let timetable = Timetable::new(&track, &conventional);
    let profile = DriveProfile::new(&track, &timetable, &conventional, BrakingStyle::comfort());
    let mut driver = Driver::new(&track, &timetable, profile, &conventional);
    let mut train = Train::new(&cfg, 0.55).unwrap();
    train.set_engines_running();
    let mut reference = ReferenceDrive::new();
    let mut cmd = TrainCommand::idle(train.unit_count());
    let mut meas = TrainMeasurements::default();
    let dt = 0.01;
    let limit = 2.0 * timetable.journey_time_s() / dt;
    let mut steps = 0u64;
    // engines on before departure
    for c in cmd.units.iter_mut() {
        c.engine_on = true;
    }
    while !driver.finished() {
        train.measurements_into(&mut meas);
        let x = train.position_m();
        let g = track.grade_rad(x);
        let d = driver.step(dt, x, train.speed_mps(), g);
        reference.command(&train, &meas, &d, &mut cmd);
        train.step(dt, &cmd, g);
        steps += 1;
        assert!((steps as f64) < limit, "journey does not finish");
    }
    Outcome {
        time_s: train.time_s(),
        train,
        driver,
        timetable,
    }
}

#[test]
fn diesel_round_trip_balance_schedule_limits_fuel() {
    let o = run("staudenbahn", "vt642-diesel");
    let l = o.train.energy();
    let sched = o.timetable.journey_time_s();
    let km = o.train.position_m() / 1000.0;
    let lpkm = o.train.fuel_l() / km;
    eprintln!(
        "diesel staudenbahn: {:.1} km, {:.1} s (scheduled {:.1} s), fuel {:.2} L = {:.3} L/km, balance rel. error {:.2e}",
        km,
        o.time_s,
        sched,
        o.train.fuel_l(),
        lpkm,
        l.relative_error()
    );
    for (name, j) in l.rows() {
        eprintln!("  {name:>22} {:>10.2} MJ", j / 1e6);
    }
    assert!(l.relative_error() < 0.005, "energy balance {:e}", l.relative_error());
    assert!((o.time_s - sched).abs() / sched < 0.02, "time {} vs {}", o.time_s, sched);
    assert_eq!(o.driver.speed_limit_violations(), 0);
    assert!((0.45..=1.0).contains(&lpkm), "{lpkm} L/km");
    // stopped at the last stop
    assert!((o.train.position_m() - 2.0 * 26_961.0).abs() < 2.0, "{}", o.train.position_m());
}

#[test]
#[ignore]
fn debug_sequences() {
    let o = run("staudenbahn-oneway", "vt642-diesel");
    for (k, (s, p)) in o.timetable.sequences.iter().zip(o.driver.profile().sequences.iter()).enumerate() {
        eprintln!(
            "{k}: tmin {:.1} sched {:.1} planned {:.1} actual {:.1} cruise {:.2} feasible {}",
            s.technical_minimum_s, s.run_time_s, p.planned_time_s, o.driver.run_times_s()[k], p.cruise_mps * 3.6, p.feasible
        );
    }
}
