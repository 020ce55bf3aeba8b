//! `sitefleet replan DIR --event EVENT [--fleet F] [--deadline S]`: an emergency on a plan.
//!
//! Reads `DIR/grid.json`, `DIR/plan.json` (or `--plan FILE`, e.g. an earlier `replan.json`, so
//! replans chain) and the fleet (by default the one the plan names), applies the event — `delay:M:T:D` (machine M loses D steps at time T), `breakdown:M:T`
//! (machine M stops for good at T) or `block:X,Y:T` (cell (X, Y) is closed from T on) — replans
//! from the fleet's state at T with [`crate::plan::replan`], writes `DIR/replan.json` (or `--out
//! FILE`; plan.json's format plus the event and the outcome) and prints a short summary. A bad
//! event exits 2 naming the problem; a replan that cannot finish exits 1.
//!
//! Chaining: the event JSON keeps the events before it under `"after"`. On a chained input,
//! machines whose paths end short of their goals (broken down, waiting for a human, sent
//! midway) stay where their paths end, the cells earlier events blocked stay blocked, and the
//! new event may not come before the last one.

use std::path::PathBuf;

use anyhow::anyhow;
use serde_json::json;

use super::Failure;
use super::plan::{PlanDoc, Stage, incomplete, solver_name, write_json};
use crate::plan::replan::{self, Event, Outcome, Replan, ReplanError};
use crate::plan::{Agent, Cell, Instance};

/// What the events before this one (a chained input) left behind.
struct Earlier {
    /// Cells blocked by earlier events.
    closed: Vec<Cell>,
}

impl Earlier {
    /// Reads the chain of `doc`'s events (`"after"` links); the new event at `at` may not come
    /// before the latest of them.
    fn of(doc: &PlanDoc, path: &std::path::Path, at: usize) -> Result<Earlier, Failure> {
        let bad = |why: String| Failure::bad_input(anyhow!("{}: {why}", path.display()));
        let mut closed = Vec::new();
        let mut next = doc.event.as_ref();
        let mut latest = None;
        while let Some(event) = next {
            let when = event["at"]
                .as_u64()
                .ok_or_else(|| bad(format!("event {event} has no time \"at\"")))?;
            latest = latest.max(Some(when));
            if event["kind"] == "block" {
                let cell = event["cell"]
                    .as_array()
                    .and_then(|c| {
                        Some(Cell::new(
                            c.first()?.as_u64()? as u32,
                            c.get(1)?.as_u64()? as u32,
                        ))
                    })
                    .ok_or_else(|| bad(format!("block event {event} has no cell [x, y]")))?;
                closed.push(cell);
            }
            next = event.get("after");
        }
        if let Some(latest) = latest
            && (at as u64) < latest
        {
            return Err(bad(format!(
                "the new event at t = {at} comes before this plan's last event at t = {latest}"
            )));
        }
        Ok(Earlier { closed })
    }
}

/// True when `a` and `b` name the same file (or the same path, if `a` does not exist yet).
fn same_file(a: &std::path::Path, b: &std::path::Path) -> bool {
    match (a.canonicalize(), b.canonicalize()) {
        (Ok(a), Ok(b)) => a == b,
        _ => a == b,
    }
}

/// Arguments of `sitefleet replan`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// The directory holding grid.json and plan.json; replan.json is written there.
    pub dir: PathBuf,
    /// What happened: `delay:M:T:D`, `breakdown:M:T` or `block:X,Y:T` (M a machine id, T a time
    /// step of the plan, D steps, X,Y a cell).
    #[arg(long, value_name = "EVENT")]
    pub event: String,
    /// The fleet file (default: the one plan.json was planned for).
    #[arg(long, value_name = "FILE")]
    pub fleet: Option<PathBuf>,
    /// Seconds the replanning may take.
    #[arg(long, value_name = "SEC", default_value_t = 5.0)]
    pub deadline: f64,
    /// The plan to repair (default: DIR/plan.json); an earlier replan.json chains the events.
    #[arg(long, value_name = "FILE")]
    pub plan: Option<PathBuf>,
    /// Where to write the repaired plan (default: DIR/replan.json); never the input plan.
    #[arg(long, value_name = "FILE")]
    pub out: Option<PathBuf>,
}

/// Runs `sitefleet replan`.
pub fn run(args: &Args) -> Result<(), Failure> {
    let deadline = super::seconds("--deadline", args.deadline)?;
    let input = args
        .plan
        .clone()
        .unwrap_or_else(|| args.dir.join("plan.json"));
    let out = args
        .out
        .clone()
        .unwrap_or_else(|| args.dir.join("replan.json"));
    if same_file(&input, &out) {
        return Err(Failure::bad_input(anyhow!(
            "--out {} is the input plan; the input is never overwritten, choose another --out",
            out.display()
        )));
    }
    let old = PlanDoc::load(&input)?;
    let fleet_path = args
        .fleet
        .clone()
        .unwrap_or_else(|| PathBuf::from(&old.fleet));
    let stage = Stage::load(&args.dir, &fleet_path)?;
    let paths = old_paths(&old, &stage.instance)?;
    let event = parse_event(&args.event, &stage.instance).map_err(Failure::bad_input)?;
    let earlier = Earlier::of(&old, &input, event.at())?;
    // Machines stopped short of their goals by earlier events stay where their paths end.
    let agents = stage
        .instance
        .agents()
        .iter()
        .zip(&paths)
        .map(|(a, path)| Agent {
            goal: path[path.len() - 1],
            ..a.clone()
        })
        .collect();
    let instance = Instance::new(stage.instance.grid().clone(), agents)
        .map_err(|e| Failure::bad_input(anyhow!(e).context(format!("{}", input.display()))))?;
    let spinner = super::progress::stage("replanning");
    let replanned = replan::replan_closed(&instance, &paths, &earlier.closed, &event, deadline)
        .map_err(|error| match error {
            ReplanError::Plan(error) => incomplete(
                error,
                &format!(
                    "cannot replan after {} within {} s",
                    args.event, args.deadline
                ),
            ),
            error => Failure::bad_input(anyhow!(error).context(format!("--event {}", args.event))),
        })?;
    drop(spinner);

    let names: Vec<&str> = stage
        .instance
        .agents()
        .iter()
        .map(|a| a.name.as_str())
        .collect();
    let mut doc = stage.document(&replanned.paths, &fleet_path);
    let suffix_cost = replanned.suffix.as_ref().map_or(0, |s| s.plan.soc);
    let suffix_lb = replanned.suffix.as_ref().map_or(0, |s| s.plan.lower_bound);
    doc.lower_bound = doc.sum_of_costs - suffix_cost + suffix_lb;
    (doc.solver, doc.optimal) = match (&replanned.outcome, &replanned.suffix) {
        (Outcome::HoldAndResume { .. }, _) => ("hold and resume".into(), false),
        (_, Some(s)) => (solver_name(&s.plan), s.plan.is_optimal),
        (_, None) => ("none: no machine left to move".into(), true),
    };
    doc.planning_s = replanned.runtime_s;
    for (i, machine) in doc.machines.iter_mut().enumerate() {
        // A machine an earlier event stopped short of its goal keeps that event's status.
        let stopped_before = paths[i].last() != Some(&stage.instance.agents()[i].goal)
            && event.at() + 1 >= paths[i].len();
        machine.status = match &old.machines[i].status {
            Some(earlier) if stopped_before => Some(earlier.clone()),
            _ => Some(status(&replanned, &paths, i).into()),
        };
    }
    let mut event_doc = event_json(&event, &names);
    if let Some(before) = old.event {
        event_doc["after"] = before;
    }
    doc.event = Some(event_doc);
    doc.outcome = Some(outcome_json(&replanned, &names));
    write_json(&out, &doc)?;

    super::progress::sayln!("{}", summary(&replanned, &names, &args.event));
    super::progress::sayln!(
        "sum of costs {:.1} (was {:.1}), makespan {} steps (was {}); {} in {:.3} s",
        doc.sum_of_costs as f64 / f64::from(doc.cost_scale),
        old.sum_of_costs as f64 / f64::from(old.cost_scale),
        doc.makespan,
        old.makespan,
        doc.solver,
        replanned.runtime_s
    );
    super::progress::sayln!("wrote {}", out.display());
    Ok(())
}

/// The paths of plan.json, checked against the fleet's machines (same ids, same order).
fn old_paths(old: &PlanDoc, instance: &Instance) -> Result<Vec<Vec<Cell>>, Failure> {
    let agents = instance.agents();
    if old.machines.len() != agents.len() {
        return Err(Failure::bad_input(anyhow!(
            "plan.json has {} machines but the fleet {} has {}; re-run `sitefleet plan`",
            old.machines.len(),
            old.fleet,
            agents.len()
        )));
    }
    if let Some((m, a)) = old
        .machines
        .iter()
        .zip(agents)
        .find(|(m, a)| m.id != a.name)
    {
        return Err(Failure::bad_input(anyhow!(
            "plan.json lists machine {:?} where the fleet has {:?}; re-run `sitefleet plan`",
            m.id,
            a.name
        )));
    }
    Ok(old
        .machines
        .iter()
        .map(|m| m.cells.iter().map(|&[x, y]| Cell::new(x, y)).collect())
        .collect())
}

/// `delay:M:T:D`, `breakdown:M:T` or `block:X,Y:T`, with machine ids resolved to agents.
fn parse_event(text: &str, instance: &Instance) -> anyhow::Result<Event> {
    const FORMS: &str = "delay:MACHINE:T:STEPS, breakdown:MACHINE:T or block:X,Y:T";
    let bad = |why: String| anyhow!("--event {text:?}: {why} (expected {FORMS})");
    let number = |s: &str, what: &str| {
        s.trim()
            .parse::<usize>()
            .map_err(|_| bad(format!("{what} {s:?} is not a non-negative integer")))
    };
    let machine = |name: &str| {
        instance
            .agents()
            .iter()
            .position(|a| a.name == name)
            .ok_or_else(|| {
                let ids: Vec<&str> = instance.agents().iter().map(|a| a.name.as_str()).collect();
                bad(format!(
                    "unknown machine {name:?}; the fleet has {}",
                    ids.join(", ")
                ))
            })
    };
    let (kind, rest) = text
        .split_once(':')
        .ok_or_else(|| bad("no event kind".into()))?;
    // Machine ids come first and may themselves hold ':', so the numbers are split off the end.
    match kind {
        "delay" => {
            let mut parts = rest.rsplitn(3, ':');
            let (Some(steps), Some(at), Some(name)) = (parts.next(), parts.next(), parts.next())
            else {
                return Err(bad(
                    "a delay needs a machine, a time and a number of steps".into()
                ));
            };
            Ok(Event::Delay {
                agent: machine(name)?,
                at: number(at, "time")?,
                steps: number(steps, "steps")?,
            })
        }
        "breakdown" => {
            let (name, at) = rest
                .rsplit_once(':')
                .ok_or_else(|| bad("a breakdown needs a machine and a time".into()))?;
            Ok(Event::Breakdown {
                agent: machine(name)?,
                at: number(at, "time")?,
            })
        }
        "block" => {
            let (cell, at) = rest
                .rsplit_once(':')
                .ok_or_else(|| bad("a block needs a cell and a time".into()))?;
            let (x, y) = cell
                .split_once(',')
                .ok_or_else(|| bad(format!("cell {cell:?} is not X,Y")))?;
            let coordinate = |s: &str| {
                s.trim()
                    .parse::<u32>()
                    .map_err(|_| bad(format!("cell {cell:?} is not two non-negative integers")))
            };
            Ok(Event::Block {
                cell: Cell::new(coordinate(x)?, coordinate(y)?),
                at: number(at, "time")?,
            })
        }
        other => Err(bad(format!("unknown event kind {other:?}"))),
    }
}

/// What became of agent `i`, for its `status` in replan.json.
fn status(r: &Replan, old: &[Vec<Cell>], i: usize) -> &'static str {
    let t = r.event.at();
    match (&r.event, &r.outcome) {
        (Event::Breakdown { agent, .. }, _) if *agent == i => "broken_down",
        (_, Outcome::WaitForHuman { agents }) if agents.contains(&i) => "waiting_for_human",
        (_, Outcome::Midway { agent, .. }) if *agent == i => "midway",
        (_, Outcome::HoldAndResume { agents }) if agents.contains(&i) => "held",
        _ if t + 1 >= old[i].len() => "arrived",
        _ if r.rerouted.contains(&i) => "rerouted",
        _ => "planned",
    }
}

fn cell_json(c: Cell) -> serde_json::Value {
    json!([c.x, c.y])
}

fn event_json(event: &Event, names: &[&str]) -> serde_json::Value {
    match *event {
        Event::Delay { agent, at, steps } => {
            json!({"kind": "delay", "machine": names[agent], "at": at, "steps": steps})
        }
        Event::Breakdown { agent, at } => {
            json!({"kind": "breakdown", "machine": names[agent], "at": at})
        }
        Event::Block { cell, at } => json!({"kind": "block", "cell": cell_json(cell), "at": at}),
    }
}

fn outcome_json(r: &Replan, names: &[&str]) -> serde_json::Value {
    let list = |agents: &[usize]| -> Vec<&str> { agents.iter().map(|&i| names[i]).collect() };
    let (kind, waiting, held, midway) = match &r.outcome {
        Outcome::Replanned => ("replanned", Vec::new(), Vec::new(), None),
        Outcome::Midway { agent, cell } => (
            "midway",
            Vec::new(),
            Vec::new(),
            Some(json!({"machine": names[*agent], "cell": cell_json(*cell)})),
        ),
        Outcome::HoldAndResume { agents } => ("hold_and_resume", Vec::new(), list(agents), None),
        Outcome::WaitForHuman { agents } => ("wait_for_human", list(agents), Vec::new(), None),
    };
    let broken = match r.event {
        Event::Breakdown { agent, .. } => Some(names[agent]),
        _ => None,
    };
    json!({
        "kind": kind,
        "rerouted": list(&r.rerouted),
        "waiting_for_human": waiting,
        "held": held,
        "broken_down": broken,
        "midway": midway,
    })
}

/// One or two sentences a site coordinator can act on.
fn summary(r: &Replan, names: &[&str], event: &str) -> String {
    let list = |agents: &[usize]| -> String {
        if agents.is_empty() {
            "none".into()
        } else {
            agents
                .iter()
                .map(|&i| names[i])
                .collect::<Vec<_>>()
                .join(", ")
        }
    };
    let moving = r.suffix.as_ref().map_or(0, |s| s.active.len());
    let head = format!(
        "{event} at t = {}: {moving} machines replanned, rerouted: {}",
        r.event.at(),
        list(&r.rerouted)
    );
    match &r.outcome {
        Outcome::Midway { agent, cell } => format!(
            "{head}\n{} goes to a midway destination ({}, {}) instead of its goal, so the others get through; dispatch it again afterwards",
            names[*agent], cell.x, cell.y
        ),
        Outcome::HoldAndResume { agents } => format!(
            "{head}\nno better plan in time: {} hold their cells for the delay, then resume their plans",
            list(agents)
        ),
        Outcome::WaitForHuman { agents } => format!(
            "{head}\nSTOP: the way is cut for {}; they stop where they are and wait for a human",
            list(agents)
        ),
        _ => head,
    }
}
