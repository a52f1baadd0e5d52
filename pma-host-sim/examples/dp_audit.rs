//! Audit of the DP's plan against its replay: per controller period the
//! chosen candidate with its price in the DP's plant model and the plant's
//! actual fuel and SOC change; per stage the forward pass's plan.
//!
//! `cargo run --release -p pma-host-sim --example dp_audit -- TRACK VEHICLE START_STOP OUT_DIR`
//! writes `OUT_DIR/periods.csv` (every period of the replay: the chosen
//! candidate, its price in the DP's model, the plant's fuel, SOC and unit
//! measurements), `plan.csv` (the forward pass per stage) and `records.csv`
//! (the profile's stage inputs). `DP_AUDIT_STAGES=k,…` prints those stages'
//! candidates; `DP_AUDIT_TOPOLOGY=individual` plans and replays with
//! individually operated units.

use anyhow::{Context, Result};
use pma_host_sim::baselines::controller::Chooser;
use pma_host_sim::baselines::dp::DpOptions;
use pma_host_sim::baselines::dp_strategy::{plant_flows, DpChooser};
use pma_host_sim::baselines::harness::CandidateSet;
use pma_host_sim::baselines::quasi_static::{battery_current_a, BatteryModel};
use pma_host_sim::baselines::run::{self, BaselineStrategy, DpSettings};
use pma_host_sim::baselines::shares::MgShares;
use pma_host_sim::scenario::ScenarioSpec;
use pma_host_sim::sim::{self, Scenario};
use pma_host_sim::strategy::StartStop;
use std::fmt::Write as _;
use std::sync::{Arc, Mutex};

#[derive(Default, Clone)]
struct Rec {
    t: f64,
    soc: f64,
    chosen: bool,
    k: usize,
    line: String,
    fuel_kgps: f64,
    p_bat_w: f64,
    dsoc: f64,
}

struct Audit {
    inner: DpChooser,
    recs: Arc<Mutex<Vec<Rec>>>,
    pack: pma_host_sim::baselines::plant_model::PlantPack,
    plant: pma_host_sim::baselines::plant_model::PlantModel,
    stages: Arc<Vec<pma_host_sim::baselines::quasi_static::Stage>>,
    lam: f64,
}

impl Chooser for Audit {
    fn choose(&mut self, set: &CandidateSet, t_s: f64, soc: f64, dt_s: f64) -> usize {
        let i = self.inner.choose(set, t_s, soc, dt_s);
        let o = &set.list[i.min(set.list.len() - 1)];
        let (f, pb) = plant_flows(&self.plant, set, o);
        let cur = battery_current_a(&self.pack, soc, pb).unwrap_or(f64::NAN);
        let cap = self.pack.capacity_as();
        let c = &o.candidate;
        let (kind, s0, s1) = match o.mg_shares {
            MgShares::Equal => ("E", c.p_mg_w / 2.0, c.p_mg_w / 2.0),
            MgShares::Moved(x) => ("M", x[0].unwrap_or(0.0), x[1].unwrap_or(0.0)),
            MgShares::Infeasible => ("I", c.p_mg_w / 2.0, c.p_mg_w / 2.0),
        };
        // the plan's stage candidate nearest to the chosen one (same mode and clutch)
        let k = self.inner.stage_at(t_s);
        let st = &self.stages[k];
        let mut best: Option<(f64, usize)> = None;
        for (j, q) in st.candidates.iter().enumerate() {
            if q.split.mode != o.mode
                || q.split.clutch_closed != c.clutch_closed
                || q.split.engine_on != c.engine_on
            {
                continue;
            }
            let dist = (q.split.engine_power_w - f64::from(c.p_ice_w)).abs()
                + (q.split.mg_power_w - f64::from(c.p_mg_w)).abs();
            if best.is_none_or(|b| dist < b.0) {
                best = Some((dist, j));
            }
        }
        let (m_dist, m_f, m_pb, m_ice, m_mg) = match best {
            Some((dd, j)) => {
                let q = &st.candidates[j];
                (
                    dd,
                    q.fuel_kgps,
                    q.battery_power_w,
                    q.split.engine_power_w,
                    q.split.mg_power_w,
                )
            }
            None => (f64::NAN, f64::NAN, f64::NAN, f64::NAN, f64::NAN),
        };
        // the best price `fuel·Δ + λ·(−ΔSOC)` at a fixed λ among the live
        // candidates and among the plan's stage candidates (per second)
        let lam = self.lam;
        let price = |f: f64, pb: f64| {
            let cur = battery_current_a(&self.pack, soc, pb).unwrap_or(f64::NAN);
            f + lam * cur / cap
        };
        let live_min = set
            .list
            .iter()
            .map(|o| {
                let (f, pb) = plant_flows(&self.plant, set, o);
                price(f, pb)
            })
            .filter(|x| x.is_finite())
            .fold(f64::INFINITY, f64::min);
        let stage_min = st
            .candidates
            .iter()
            .map(|q| price(q.fuel_kgps, q.battery_power_w))
            .filter(|x| x.is_finite())
            .fold(f64::INFINITY, f64::min);
        let mut line = String::new();
        let _ = write!(
            line,
            "{:.8},{:.8},{:.1},{:.6},{:.1},{:.1},{:.1},{:?},{:.1},{:.1},{:.1},{},{},{},{:.1},{:.1},{:.3},{:.1},{:.1},{:.1},{}",
            live_min, stage_min, m_dist, m_f, m_pb, m_ice, m_mg,
            o.mode,
            c.p_ice_w,
            c.p_mg_w,
            c.pto_w,
            u8::from(c.clutch_closed),
            u8::from(c.engine_on),
            kind,
            s0,
            s1,
            set.mg_speed_radps,
            set.aux_w,
            o.evaluation.fuel_power_w,
            o.evaluation.battery_terminal_w,
            set.list.len()
        );
        if let Ok(mut r) = self.recs.lock() {
            if let Some(last) = r.last_mut() {
                last.chosen = true;
                last.line = line;
                last.fuel_kgps = f;
                last.p_bat_w = pb;
                last.dsoc = -cur * dt_s / cap;
            }
        }
        i
    }
    fn observe(&mut self, t_s: f64, soc: f64, dt_s: f64) {
        if let Ok(mut r) = self.recs.lock() {
            r.push(Rec {
                t: t_s,
                soc,
                ..Rec::default()
            });
        }
        self.inner.observe(t_s, soc, dt_s);
    }
    fn observe_speed(&mut self, t_s: f64, speed_mps: f64, dt_s: f64) {
        self.inner.observe_speed(t_s, speed_mps, dt_s);
        if let Ok(mut r) = self.recs.lock() {
            if let Some(last) = r.last_mut() {
                last.k = self.inner.stage_at(t_s);
            }
        }
    }
    fn observe_engines(&mut self, all_running: bool) {
        self.inner.observe_engines(all_running);
    }
    fn observe_running(&mut self, running: usize, engines: usize) {
        self.inner.observe_running(running, engines);
    }
    fn full_range(&self) -> bool {
        self.inner.full_range()
    }
    fn chooses_braking(&self) -> bool {
        self.inner.chooses_braking()
    }
}

fn main() -> Result<()> {
    let a: Vec<String> = std::env::args().collect();
    let track = a.get(1).cloned().unwrap_or("staudenbahn-oneway".into());
    let vehicle = a.get(2).cloned().unwrap_or("vt642-one-engine".into());
    let ss = match a.get(3).map(String::as_str).unwrap_or("off") {
        "halt" => StartStop::Halt,
        "always" => StartStop::Always,
        _ => StartStop::Off,
    };
    let out = a.get(4).cloned().unwrap_or("/tmp/dp_audit".into());
    std::fs::create_dir_all(&out)?;
    let sc = Scenario::load(&ScenarioSpec {
        track,
        vehicle,
        ..ScenarioSpec::default()
    })?;
    let mut p = *sc.calibration.params.params();
    p.start_stop = ss;
    if std::env::var("DP_AUDIT_TOPOLOGY").as_deref() == Ok("individual") {
        p.topology = pma_core::params::Topology::Individual;
    }
    let params = p.validate().map_err(|e| anyhow::anyhow!("{e}"))?;
    let settings = DpSettings {
        options: DpOptions {
            progress: false,
            ..DpSettings::default().options
        },
        ..DpSettings::default()
    };
    let plan = run::plan_dp(&sc, &params, &settings).context("plan")?;
    let d = &plan.report;
    eprintln!(
        "plan: fuel {:.4} kg, soc end {:.5}, cost {:.4} kg, λ {:.3}",
        d.predicted_fuel_kg, d.predicted_soc_end, d.predicted_cost_kg, d.lambda_kg_per_soc
    );
    let mut st = String::from("k,soc,cost_kg,fuel_kgps,p_bat_w,p_ice,p_mg,clutch,on,mode\n");
    for (k, c) in plan.chosen.iter().enumerate() {
        let _ = writeln!(
            st,
            "{k},{:.6},{:.6},{:.6},{:.1},{:.1},{:.1},{},{},{:?}",
            plan.trajectory.soc[k],
            plan.trajectory.costs[k],
            c.fuel_kgps,
            c.battery_power_w,
            c.split.engine_power_w,
            c.split.mg_power_w,
            u8::from(c.split.clutch_closed),
            u8::from(c.split.engine_on),
            c.split.mode
        );
    }
    std::fs::write(format!("{out}/plan.csv"), st)?;
    let records = {
        use pma_host_sim::baselines::profile::StageRecorder;
        let mut rec = StageRecorder::new((plan.stage_s / sc.dt_s).round() as usize, sc.dt_s)
            .with_driveline(pma_host_sim::baselines::profile::Driveline::of(&sc.train)?);
        let ctrl = pma_host_sim::controller::Hooked {
            inner: pma_core::Pma::<64>::new(params),
            hook: |i: &pma_core::signals::Inputs, o: &pma_core::signals::Outputs| rec.push(i, o),
        };
        let mut ps = pma_host_sim::strategies::pma::PmaStrategy::new(ctrl, &params);
        sim::run(&sc, &mut ps, None)?;
        let records = rec.finish();
        let mut t = String::from("k,event,odo,v,req,w0,w1,e0w,gear,clutch,on,pto0,gbmax0,gbmax1,gbmin0,emax0,aux,pma_ice,pma_mg,pma_mode\n");
        for (k, r) in records.iter().enumerate() {
            let i = &r.inputs;
            let _ = writeln!(
                t,
                "{k},{:?},{:.2},{:.3},{:.1},{:.3},{:.3},{:.3},{},{},{},{:.1},{:.1},{:.1},{:.1},{:.1},{:.1},{:.1},{:.1},{:?}",
                r.event,
                r.odometer_m,
                i.vehicle_speed_mps,
                i.traction_power_request_w,
                i.units[0].mg_speed_radps,
                i.units[1].mg_speed_radps,
                i.units[0].engine_speed_radps,
                i.units[0].gear,
                u8::from(i.units[0].clutch_closed),
                u8::from(i.units[0].engine_running),
                i.units[0].pto_power_w,
                i.units[0].gearbox_max_power_w,
                i.units[1].gearbox_max_power_w,
                i.units[0].gearbox_min_power_w,
                i.units[0].engine_max_power_w,
                i.batteries[0].aux_power_w,
                r.pma.p_ice_w,
                r.pma.p_mg_w,
                r.pma_mode
            );
        }
        std::fs::write(format!("{out}/records.csv"), t)?;
        records
    };
    let recs = Arc::new(Mutex::new(Vec::new()));
    let chooser = Audit {
        inner: DpChooser::new(
            plan.solution.clone(),
            plan.stage_s,
            plan.plant.clone(),
            plan.profile_m.clone(),
            plan.crank_stages,
            params.start_stop == StartStop::Always,
            plan.individual,
        )?,
        recs: recs.clone(),
        pack: plan.plant.pack().context("pack")?,
        plant: plan.plant.clone(),
        stages: Arc::new(pma_host_sim::baselines::dp_strategy::build_stages(
            &params,
            &plan.plant,
            &records,
            plan.stage_s,
        )),
        lam: d.marginal_kg_per_soc,
    };
    if let Ok(ks) = std::env::var("DP_AUDIT_STAGES") {
        for k in ks.split(',').filter_map(|x| x.parse::<usize>().ok()) {
            let r = &records[k];
            eprintln!("stage {k}: {:?} {:?}", r.event, r.inputs);
            for c in &chooser.stages[k].candidates {
                eprintln!(
                    "  fuel {:.6} kg/s p_bat {:.0} W  ice {:.0} mg {:.0} on {} clutch {} {:?} follows {}",
                    c.fuel_kgps,
                    c.battery_power_w,
                    c.split.engine_power_w,
                    c.split.mg_power_w,
                    c.split.engine_on,
                    c.split.clutch_closed,
                    c.split.mode,
                    c.split.follows_engine
                );
            }
        }
    }
    eprintln!("marginal λ {:.3} kg per unit SOC", d.marginal_kg_per_soc);
    let mut strat = BaselineStrategy::new("dp", &params, chooser);
    let plant_log: Arc<Mutex<Vec<String>>> = Arc::new(Mutex::new(Vec::new()));
    let pl = plant_log.clone();
    // each battery's SOC at the end, and the largest spread between them
    let spread: Arc<Mutex<(Vec<f64>, f64)>> = Arc::new(Mutex::new((Vec::new(), 0.0)));
    let sp = spread.clone();
    let res = sim::run_with_plant_hook(&sc, &mut strat, None, |train| {
        let m = train.measurements();
        if let Ok(mut v) = sp.lock() {
            let socs: Vec<f64> = m.batteries.iter().map(|b| b.soc).collect();
            let (lo, hi) = socs
                .iter()
                .fold((f64::INFINITY, f64::NEG_INFINITY), |(l, h), &x| {
                    (l.min(x), h.max(x))
                });
            v.1 = v.1.max(hi - lo);
            v.0 = socs;
        }
        let mut s = format!(
            "{:.8},{:.8},{:.3}",
            train.fuel_kg(),
            m.batteries.iter().map(|b| b.soc).sum::<f64>() / m.batteries.len().max(1) as f64,
            m.speed_mps
        );
        for u in &m.units {
            let _ = write!(
                s,
                ",{:.2},{:.2},{:.1},{:.1},{:.1},{:.6},{},{},{},{:.1}",
                u.engine_speed_radps,
                u.mg_speed_radps,
                u.engine_power_w,
                u.mg_power_w,
                u.mg_electric_power_w,
                u.fuel_rate_kgps,
                u.gear,
                u8::from(u.clutch_closed),
                u8::from(u.engine_running),
                u.pto_power_w
            );
        }
        for b in &m.batteries {
            let _ = write!(s, ",{:.2},{:.2}", b.voltage_v, b.current_a);
        }
        if let Ok(mut v) = pl.lock() {
            v.push(s);
        }
    })?;
    let s = &res.summary;
    eprintln!(
        "replay: fuel {:.4} kg, FC_Cor {:.4} L, soc {:.5} -> {:.5}",
        s.fuel_kg, s.fc_cor_l, s.soc_start, s.soc_end
    );
    if let Ok(v) = spread.lock() {
        eprintln!(
            "batteries' SOC at the end {:?}, largest spread between them {:.5}",
            v.0, v.1
        );
    }
    let planned_kg =
        d.predicted_fuel_kg + d.lambda_kg_per_soc * (s.soc_start - d.predicted_soc_end);
    let replay_kg = s.fc_cor_l * (s.fuel_kg / s.fuel_l);
    eprintln!(
        "planned {planned_kg:.4} kg, replayed {replay_kg:.4} kg ({:+.3} %)",
        100.0 * (replay_kg / planned_kg - 1.0)
    );
    let recs = recs.lock().map_err(|_| anyhow::anyhow!("lock"))?;
    let plant = plant_log.lock().map_err(|_| anyhow::anyhow!("lock"))?;
    let mut csv = String::from(
        "p,t,soc_ctl,chosen,k,pred_fuel_kgps,pred_pbat_w,pred_dsoc,live_min,stage_min,m_dist,m_f,m_pb,m_ice,m_mg,mode,p_ice,p_mg,pto,clutch,on,shares,s0,s1,w_mg,aux,ctl_fuel_w,ctl_pbat_w,ncand,fuel_kg,soc,v,\
         e0w,m0w,e0p,m0p,m0el,f0,g0,c0,r0,pto0,e1w,m1w,e1p,m1p,m1el,f1,g1,c1,r1,pto1,ubat,ibat\n",
    );
    for (i, r) in recs.iter().enumerate() {
        let pl = plant.get(i).cloned().unwrap_or_default();
        let line = if r.chosen {
            r.line.clone()
        } else {
            ",,,,,,,,,,,,,,,,,,,,".to_string()
        };
        let _ = writeln!(
            csv,
            "{i},{:.2},{:.6},{},{},{:.6},{:.1},{:.9},{line},{pl}",
            r.t,
            r.soc,
            u8::from(r.chosen),
            r.k,
            r.fuel_kgps,
            r.p_bat_w,
            r.dsoc
        );
    }
    std::fs::write(format!("{out}/periods.csv"), csv)?;
    Ok(())
}
