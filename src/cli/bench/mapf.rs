//! `sitefleet bench mapf` runs the 60 MovingAI instances of the shared
//! benchmark (6 maps × random-1, random-2 × K = 10, 20, 50, 100, 200) and prints one row per
//! instance as it finishes (solved, runtime, sum of costs, lower bound, CT nodes) and the totals.
//! Every plan is checked with `plan::validate` after it is timed. `--weighted` runs weighted
//! grids instead, with random agents (priorities 1–3, K = 20, 50, 100, from fixed seeds):
//! generated site-like grids of 20 × 13 and 100 × 100, three cost layers with the paper's
//! weights (1/5/9, 1/5, 1/15) in rectangular patches, and the site grid the site layer builds
//! from the shipped sample `open_site.ifc` (20 × 13).
//! `--paper` times the paper's 50 machines (best and median of `--runs` runs).

use std::path::PathBuf;
use std::time::Instant;

use anyhow::Context;

use crate::cli::Failure;
use crate::pipeline;
use crate::plan::{self, HighLevelHeuristic, Options, PlanError, movingai};
use crate::site::{Rules, SiteGrid};

/// Arguments of `sitefleet bench mapf`.
#[derive(Debug, clap::Args)]
pub struct MapfArgs {
    /// The folder with the `.map` and `.scen` files.
    #[arg(long, default_value = "../shared/mapf_bench")]
    pub dir: PathBuf,
    /// Seconds per instance.
    #[arg(long, value_name = "SEC", default_value_t = 60.0)]
    pub time_limit: f64,
    /// Bounded-suboptimal search with this W.
    #[arg(long, value_name = "W")]
    pub suboptimality: Option<f64>,
    /// Plain CBS: every improvement off.
    #[arg(long)]
    pub plain: bool,
    /// High-level heuristic: zero, cg, wdg (pairs only), wdg-triples or wdg-components (default:
    /// wdg-components, or zero with --plain).
    #[arg(long)]
    pub heuristic: Option<String>,
    /// Turn conflict prioritisation off.
    #[arg(long)]
    pub no_prioritize: bool,
    /// Turn bypass off.
    #[arg(long)]
    pub no_bypass: bool,
    /// Turn target reasoning off.
    #[arg(long)]
    pub no_target: bool,
    /// Turn rectangle reasoning off.
    #[arg(long)]
    pub no_rectangle: bool,
    /// Turn corridor reasoning off.
    #[arg(long)]
    pub no_corridor: bool,
    /// Turn dependency splitting (dependent pairs made to arrive later, one per child) off.
    #[arg(long)]
    pub no_dependency: bool,
    /// Turn conflict gains (the conflict whose last split raised both children's f the most is
    /// split first) off.
    #[arg(long)]
    pub no_gains: bool,
    /// Turn independence detection (groups of agents that do not meet planned apart) off.
    #[arg(long)]
    pub no_independence: bool,
    /// Turn the joint-state search for merged groups of up to four agents off (CBS solves them).
    #[arg(long)]
    pub no_joint: bool,
    /// Turn the incumbent (an anytime plan CBS asks for after 64 CT nodes) off.
    #[arg(long)]
    pub no_incumbent: bool,
    /// Focal mode: turn off the optimal search that raises the lower bound beside focal search
    /// while an incumbent waits for its proof.
    #[arg(long)]
    pub no_bound_search: bool,
    /// LNS iterations that improve a focal plan CBS does not prove optimal (0: none).
    #[arg(long, value_name = "N")]
    pub polish: Option<u64>,
    /// The paper's 50-machine instance instead (optimal, best of `--runs` runs).
    #[arg(long)]
    pub paper: bool,
    /// The paper's instance file (origin bottom-left, as the paper draws it).
    #[arg(long, default_value = "../shared/paper/map2-50-agents.json")]
    pub paper_file: PathBuf,
    /// How CBS finds the first paths: table or bidirectional.
    #[arg(long, value_name = "HOW", default_value = "table")]
    pub initial_paths: String,
    /// Time the initial paths instead of solving: distance tables + table-driven A* against
    /// the paper's bidirectional A*, per instance (costs checked equal).
    #[arg(long)]
    pub compare_initial: bool,
    /// Runs of the paper's instance; the best and the median time are printed.
    #[arg(long, default_value_t = 20)]
    pub runs: usize,
    /// Only maps whose name contains this (with `--weighted`: `weighted-20x13`,
    /// `weighted-100x100`, `site-open_site`).
    #[arg(long)]
    pub only: Option<String>,
    /// Weighted grids instead of the MovingAI set: generated ones (20 × 13 and 100 × 100) and
    /// the site grid of the shipped sample `open_site.ifc` (20 × 13), random agents on each.
    #[arg(long)]
    pub weighted: bool,
    /// Agent counts to run (comma-separated; `--weighted` uses 20,50,100 unless given).
    #[arg(long, value_delimiter = ',')]
    pub k: Option<Vec<usize>>,
}

/// The shipped sample whose site grid `--weighted` also runs.
const SITE_SAMPLE: &str = "open_site";

const MAPS: [&str; 6] = [
    "empty-32-32",
    "random-32-32-20",
    "maze-32-32-2",
    "room-64-64-8",
    "warehouse-10-20-10-2-1",
    "den520d",
];

/// Runs `sitefleet bench mapf`.
pub fn run(args: &MapfArgs) -> Result<(), Failure> {
    let mut base = if args.plain {
        Options::plain()
    } else {
        Options::default()
    };
    if let Some(h) = &args.heuristic {
        base.heuristic = match h.as_str() {
            "zero" => HighLevelHeuristic::Zero,
            "cg" => HighLevelHeuristic::Cg,
            "wdg" => HighLevelHeuristic::Wdg,
            "wdg-triples" => HighLevelHeuristic::WdgTriples,
            "wdg-components" => HighLevelHeuristic::WdgComponents,
            other => {
                return Err(Failure::bad_input(anyhow::anyhow!(
                    "--heuristic must be zero, cg, wdg, wdg-triples or wdg-components, found \
                     {other:?}"
                )));
            }
        };
    }
    base.prioritize_conflicts &= !args.no_prioritize;
    base.bypass &= !args.no_bypass;
    base.target_reasoning &= !args.no_target;
    base.rectangle_reasoning &= !args.no_rectangle;
    base.corridor_reasoning &= !args.no_corridor;
    base.dependency_splitting &= !args.no_dependency;
    base.conflict_gains &= !args.no_gains;
    base.independence &= !args.no_independence;
    base.joint_search &= !args.no_joint;
    if args.no_incumbent {
        base.incumbent_after = None;
    }
    if args.no_bound_search {
        base.bound_search = None;
    }
    if let Some(n) = args.polish {
        base.polish_iterations = n;
    }
    base.initial_paths = crate::cli::mapf::initial_paths(&args.initial_paths)?;
    if args.paper {
        return paper(args, &base);
    }
    // The deadline is an instant: each instance gets its own, made just before it starts.
    let options = || -> Result<Options, Failure> {
        let timed = crate::cli::mapf::options(args.suboptimality, args.time_limit)?;
        Ok(Options {
            suboptimality: timed.suboptimality,
            halt: timed.halt,
            ..base.clone()
        })
    };
    println!(
        "{:<24} {:<9} {:>4} {:>6} {:>9} {:>8} {:>8} {:>9} {:>6} {:>6} {:>6}",
        "map", "scen", "k", "solved", "runtime_s", "soc", "lb", "ct_nodes", "rect", "corr", "dep"
    );
    if args.compare_initial {
        return compare_initial(args);
    }
    let mut tally = Tally::default();
    if args.weighted {
        let ks = args.k.clone().unwrap_or_else(|| vec![20, 50, 100]);
        let wanted = |name: &str| args.only.as_ref().is_none_or(|o| name.contains(o.as_str()));
        for (width, height) in [(20, 13), (100, 100)] {
            let name = format!("weighted-{width}x{height}");
            if !wanted(&name) {
                continue;
            }
            for &k in &ks {
                let instance = weighted_instance(width, height, k).map_err(Failure::internal)?;
                bench_one(&name, "seed-1", k, &instance, &options()?, &mut tally)?;
            }
        }
        let name = format!("site-{SITE_SAMPLE}");
        if wanted(&name) {
            let site = site_grid()?;
            for &k in &ks {
                let instance = site_instance(&site, k)?;
                bench_one(&name, "seed-1", k, &instance, &options()?, &mut tally)?;
            }
        }
    } else {
        let ks = args.k.clone().unwrap_or_else(|| vec![10, 20, 50, 100, 200]);
        for map in MAPS
            .iter()
            .filter(|m| args.only.as_ref().is_none_or(|o| m.contains(o.as_str())))
        {
            for scen in ["random-1", "random-2"] {
                for &k in &ks {
                    let instance = movingai::read_instance(
                        &args.dir.join(format!("{map}.map")),
                        &args.dir.join(format!("{map}-{scen}.scen")),
                        k,
                    )
                    .map_err(Failure::bad_input)?;
                    bench_one(map, scen, k, &instance, &options()?, &mut tally)?;
                }
            }
        }
    }
    let mean = if tally.solved > 0 {
        tally.solved_runtime / f64::from(tally.solved)
    } else {
        0.0
    };
    println!(
        "solved {} of {} in {:.1} s total, {mean:.3} s mean per solved instance (limit {} s each)",
        tally.solved, tally.total, tally.runtime, args.time_limit
    );
    Ok(())
}

#[derive(Default)]
struct Tally {
    solved: u32,
    total: u32,
    runtime: f64,
    solved_runtime: f64,
}

/// Solves, validates and prints one row (flushed at once, so a partial run is useful).
fn bench_one(
    map: &str,
    scen: &str,
    k: usize,
    instance: &plan::Instance,
    options: &Options,
    tally: &mut Tally,
) -> Result<(), Failure> {
    let started = Instant::now();
    let result = plan::solve(instance, options);
    let seconds = started.elapsed().as_secs_f64();
    tally.total += 1;
    tally.runtime += seconds;
    match result {
        Ok(plan) => {
            let cost = plan::validate(instance, &plan.paths).map_err(|e| {
                Failure::internal(anyhow::anyhow!("{map} {scen} k={k}: invalid plan: {e}"))
            })?;
            if cost.soc != plan.soc {
                return Err(Failure::internal(anyhow::anyhow!(
                    "{map} {scen} k={k}: soc {} but recomputed {}",
                    plan.soc,
                    cost.soc
                )));
            }
            tally.solved += 1;
            tally.solved_runtime += seconds;
            println!(
                "{map:<24} {scen:<9} {k:>4} {:>6} {seconds:>9.3} {:>8} {:>8} {:>9} {:>6} {:>6} {:>6}",
                "yes",
                plan.soc,
                plan.lower_bound,
                plan.stats.nodes_expanded,
                plan.stats.rectangle_splits,
                plan.stats.corridor_splits,
                plan.stats.dependency_splits
            );
        }
        Err(PlanError::Halted {
            lower_bound,
            upper_bound,
            stats,
            ..
        }) => {
            // An unproven incumbent's cost, in brackets.
            let soc = upper_bound.map_or("-".to_string(), |u| format!("({u})"));
            let searched = stats.map_or("-".to_string(), |s| {
                format!(
                    "{:>9} {:>6} {:>6} {:>6}",
                    s.nodes_expanded, s.rectangle_splits, s.corridor_splits, s.dependency_splits
                )
            });
            println!(
                "{map:<24} {scen:<9} {k:>4} {:>6} {seconds:>9.3} {soc:>8} {lower_bound:>8} {searched:>9}",
                "no"
            );
        }
        Err(e) => {
            return Err(Failure::internal(anyhow::anyhow!(
                "{map} {scen} k={k}: {e}"
            )));
        }
    }
    std::io::Write::flush(&mut std::io::stdout()).map_err(Failure::internal)?;
    Ok(())
}

/// Times every instance's initial paths both ways and prints one row each and the totals.
/// The table side includes building the distance tables (`Instance::new`), which CBS needs
/// anyway for its heuristics, but which the paper's bidirectional A* does without.
fn compare_initial(args: &MapfArgs) -> Result<(), Failure> {
    println!(
        "{:<24} {:<9} {:>4} {:>10} {:>10} {:>10} {:>10}",
        "map", "scen", "k", "tables_ms", "astar_ms", "table_ms", "bidir_ms"
    );
    let ks = args.k.clone().unwrap_or_else(|| vec![10, 20, 50, 100, 200]);
    let (mut table_total, mut bidir_total) = (0.0, 0.0);
    for map in MAPS
        .iter()
        .filter(|m| args.only.as_ref().is_none_or(|o| m.contains(o.as_str())))
    {
        for scen in ["random-1", "random-2"] {
            for &k in &ks {
                let read = movingai::read_instance(
                    &args.dir.join(format!("{map}.map")),
                    &args.dir.join(format!("{map}-{scen}.scen")),
                    k,
                )
                .map_err(Failure::bad_input)?;
                let started = Instant::now();
                let instance = plan::Instance::new(read.grid().clone(), read.agents().to_vec())
                    .map_err(Failure::internal)?;
                let tables = started.elapsed().as_secs_f64();
                let started = Instant::now();
                let by_table = plan::initial_paths(&instance, plan::InitialPaths::Table);
                let astar = started.elapsed().as_secs_f64();
                let started = Instant::now();
                let by_bidir = plan::initial_paths(&instance, plan::InitialPaths::Bidirectional);
                let bidir = started.elapsed().as_secs_f64();
                let costs = |paths: &[(Vec<plan::Cell>, u64)]| -> Vec<u64> {
                    paths.iter().map(|p| p.1).collect()
                };
                if costs(&by_table) != costs(&by_bidir) || by_table.len() != k {
                    return Err(Failure::internal(anyhow::anyhow!(
                        "{map} {scen} k={k}: the two searches disagree on the cheapest costs"
                    )));
                }
                table_total += tables + astar;
                bidir_total += bidir;
                println!(
                    "{map:<24} {scen:<9} {k:>4} {:>10.3} {:>10.3} {:>10.3} {:>10.3}",
                    tables * 1e3,
                    astar * 1e3,
                    (tables + astar) * 1e3,
                    bidir * 1e3
                );
            }
        }
    }
    println!(
        "total: tables + table A* {:.1} ms, bidirectional A* {:.1} ms",
        table_total * 1e3,
        bidir_total * 1e3
    );
    Ok(())
}

/// Solves the paper's 50 machines `args.runs` times and prints the best and median time, the
/// sum of costs and whether it is optimal (the paper: 192 steps, 6.8 s on its weighted map).
fn paper(args: &MapfArgs, options: &Options) -> Result<(), Failure> {
    let instance = paper_instance(&args.paper_file).map_err(Failure::bad_input)?;
    let time_limit = crate::cli::seconds("--time-limit", args.time_limit)?;
    let mut times = Vec::with_capacity(args.runs.max(1));
    let mut last = None;
    for _ in 0..args.runs.max(1) {
        let timed = Options {
            halt: plan::Halt::after(time_limit),
            ..options.clone()
        };
        let started = Instant::now();
        let plan = plan::solve(&instance, &timed).map_err(|e| {
            Failure::internal(anyhow::anyhow!("{}: {e}", args.paper_file.display()))
        })?;
        times.push(started.elapsed().as_secs_f64());
        last = Some(plan);
    }
    let plan = last.expect("at least one run");
    let cost = plan::validate(&instance, &plan.paths)
        .map_err(|e| Failure::internal(anyhow::anyhow!("invalid plan: {e}")))?;
    times.sort_by(f64::total_cmp);
    println!(
        "paper map 2, {} machines: best {:.2} ms, median {:.2} ms of {} runs; soc {} (validated {}), \
         lower bound {}, optimal {}, makespan {}, ct nodes {}",
        instance.n_agents(),
        times[0] * 1e3,
        times[times.len() / 2] * 1e3,
        times.len(),
        plan.soc,
        cost.soc,
        plan.lower_bound,
        plan.is_optimal,
        plan.makespan,
        plan.stats.nodes_expanded
    );
    Ok(())
}

/// The paper's instance file as a planning problem: an open grid with unit costs (the paper's
/// weights are only drawn, not given), its origin moved from the bottom-left to our top-left.
fn paper_instance(file: &std::path::Path) -> anyhow::Result<plan::Instance> {
    use anyhow::Context;
    let text =
        std::fs::read_to_string(file).with_context(|| format!("reading {}", file.display()))?;
    let json: serde_json::Value =
        serde_json::from_str(&text).with_context(|| format!("parsing {}", file.display()))?;
    let number = |v: &serde_json::Value, what: &str| -> anyhow::Result<u32> {
        v.as_u64()
            .and_then(|n| u32::try_from(n).ok())
            .with_context(|| format!("{}: {what} is not a small whole number", file.display()))
    };
    let width = number(&json["grid"]["width"], "grid.width")?;
    let height = number(&json["grid"]["height"], "grid.height")?;
    let cell = |v: &serde_json::Value, what: &str| -> anyhow::Result<plan::Cell> {
        let (x, y) = (number(&v[0], what)?, number(&v[1], what)?);
        anyhow::ensure!(
            x < width && y < height,
            "{}: {what} ({x}, {y}) is outside the grid",
            file.display()
        );
        Ok(plan::Cell::new(x, height - 1 - y))
    };
    let agents = json["agents"]
        .as_array()
        .with_context(|| format!("{}: no agents array", file.display()))?
        .iter()
        .enumerate()
        .map(|(i, a)| {
            let name = a["name"]
                .as_str()
                .map_or_else(|| format!("agent{i}"), str::to_owned);
            let start = cell(&a["start"], &format!("agent {name}'s start"))?;
            let goal = cell(&a["goal"], &format!("agent {name}'s goal"))?;
            Ok(plan::Agent::new(name, start, goal))
        })
        .collect::<anyhow::Result<Vec<_>>>()?;
    let grid = plan::Grid::new(width, height, vec![Some(1); (width * height) as usize])?;
    Ok(plan::Instance::new(grid, agents)?)
}

/// A small deterministic generator (64-bit LCG, Knuth's constants).
struct Lcg(u64);

impl Lcg {
    fn below(&mut self, n: u32) -> u32 {
        self.0 = self
            .0
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        ((self.0 >> 33) % u64::from(n)) as u32
    }
}

/// A site-like open grid: each of three layers (the paper's weights 1/5/9, 1/5 and 1/15) is 1
/// outside and its higher values inside random rectangular patches; a cell's step cost is the
/// sum of what the layers raise it by, plus 1: from 1 to 27. `k` agents as [`random_fleet`]
/// places them.
fn weighted_instance(width: u32, height: u32, k: usize) -> anyhow::Result<plan::Instance> {
    let mut rng = Lcg(u64::from(width) << 32 | u64::from(height) << 16 | k as u64);
    let n = (width * height) as usize;
    let mut costs = vec![1u32; n];
    let patches = (width * height / 40).max(4);
    for layer in [&[5u32, 9][..], &[5], &[15]] {
        let mut values = vec![1u32; n];
        for _ in 0..patches {
            let value = layer[rng.below(layer.len() as u32) as usize];
            let (x0, y0) = (rng.below(width), rng.below(height));
            let (w, h) = (
                1 + rng.below((width / 4).max(1)),
                1 + rng.below((height / 4).max(1)),
            );
            for y in y0..(y0 + h).min(height) {
                for x in x0..(x0 + w).min(width) {
                    let v = &mut values[(y * width + x) as usize];
                    *v = (*v).max(value);
                }
            }
        }
        for (cost, value) in costs.iter_mut().zip(values) {
            *cost += value - 1;
        }
    }
    let costs = costs.into_iter().map(Some).collect();
    random_fleet(width, height, costs, k, &mut rng)
}

/// The shipped sample `ifc_samples/open_site.ifc` through the site layer with the built-in
/// rules: 20 × 13 cells of 10 m, its fences, buildings and crane zones blocked or weighted as
/// `sitefleet import` makes them. Read once for all agent counts.
fn site_grid() -> Result<SiteGrid, Failure> {
    let path = pipeline::sample_path(SITE_SAMPLE).map_err(crate::cli::run::failure)?;
    let imported =
        pipeline::import(&path, &Rules::builtin(), None).map_err(crate::cli::run::failure)?;
    Ok(imported.grid)
}

/// `grid` with `k` agents as [`random_fleet`] places them.
fn site_instance(grid: &SiteGrid, k: usize) -> Result<plan::Instance, Failure> {
    let costs = grid.step_costs(grid.cost_scale);
    let mut rng = Lcg(k as u64);
    random_fleet(grid.width as u32, grid.height as u32, costs, k, &mut rng)
        .with_context(|| format!("cannot place {k} agents on the {SITE_SAMPLE} sample's grid"))
        .map_err(Failure::bad_input)
}

/// `k` agents on the free cells of a `width` × `height` grid of `costs`, from `rng`: the starts
/// are the first `k` cells of a shuffle of the free cells, the goals the next `k`, wrapping
/// round to the start cells where there are fewer than `2k` (so no agent's goal is its own
/// start); priorities 1–3.
fn random_fleet(
    width: u32,
    height: u32,
    costs: Vec<Option<u32>>,
    k: usize,
    rng: &mut Lcg,
) -> anyhow::Result<plan::Instance> {
    let mut cells: Vec<u32> = (0..costs.len() as u32)
        .filter(|&i| costs[i as usize].is_some())
        .collect();
    let n = cells.len();
    anyhow::ensure!(
        k < n,
        "{k} agents need more than {k} free cells; the {width} x {height} grid has {n}"
    );
    // A Fisher–Yates shuffle.
    for i in (1..n).rev() {
        cells.swap(i, rng.below(i as u32 + 1) as usize);
    }
    let cell = |i: u32| plan::Cell::new(i % width, i / width);
    let agents = (0..k)
        .map(|i| {
            let (start, goal) = (cells[i], cells[(k + i) % n]);
            let mut agent = plan::Agent::new(format!("m{i}"), cell(start), cell(goal));
            agent.priority = 1 + rng.below(3);
            agent
        })
        .collect();
    let grid = plan::Grid::new(width, height, costs)?;
    Ok(plan::Instance::new(grid, agents)?)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn weighted_grids_are_seeded_and_use_the_layer_weights() {
        let a = weighted_instance(20, 13, 20).unwrap();
        let b = weighted_instance(20, 13, 20).unwrap();
        assert_eq!(a.n_agents(), 20);
        let cells = |i: &plan::Instance| -> Vec<(plan::Cell, plan::Cell)> {
            (0..i.n_agents())
                .map(|n| (i.agents()[n].start, i.agents()[n].goal))
                .collect()
        };
        assert_eq!(cells(&a), cells(&b), "same seed, same fleet");
        let grid = a.grid();
        let costs: Vec<u32> = (0..13)
            .flat_map(|y| (0..20).map(move |x| plan::Cell::new(x, y)))
            .filter_map(|c| grid.id(c).and_then(|id| grid.cost(id)))
            .collect();
        assert_eq!(costs.len(), 260, "the grid is open");
        assert!(costs.iter().all(|&c| (1..=27).contains(&c)));
        assert!(costs.contains(&1) && costs.iter().any(|&c| c > 5));
        assert!(
            weighted_instance(2, 2, 4).is_err(),
            "four agents, four cells"
        );
    }

    #[test]
    fn the_site_grid_comes_from_the_sample_and_takes_more_agents_than_half_its_cells() {
        // The sample ships with the crate and 100 agents fit its 177 free cells: an `unwrap`
        // that fails here is this test failing, as it should.
        let sample = site_grid().unwrap();
        let site = site_instance(&sample, 100).unwrap();
        let grid = site.grid();
        assert_eq!((grid.width(), grid.height()), (20, 13));
        let free = (0..13)
            .flat_map(|y| (0..20).map(move |x| plan::Cell::new(x, y)))
            .filter(|&c| grid.id(c).is_some_and(|id| grid.cost(id).is_some()))
            .count();
        assert!(free > 100 && free < 200, "{free} free cells");
        for agent in site.agents() {
            assert_ne!(agent.start, agent.goal, "{}", agent.name);
        }
        let again = site_instance(&sample, 100).unwrap();
        let trips = |i: &plan::Instance| -> Vec<_> {
            i.agents()
                .iter()
                .map(|a| (a.start, a.goal, a.priority))
                .collect()
        };
        assert_eq!(trips(&site), trips(&again), "same seed, same fleet");
        assert!(site_instance(&sample, free).is_err());
    }
}
