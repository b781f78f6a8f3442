//! `orion-sim plot RUN/metrics.jsonl -o curves.png|.svg`: training curves — losses, success on
//! the held-out training maps (with greedy's on the same maps as a reference line) and the
//! rollouts', and the held-out makespan. For an option-critic run: the critics' squared
//! errors, the policy and termination losses and the return per episode instead. Text is drawn with the embedded DejaVu Sans, so no
//! system fonts are needed.

use crate::error::InputError;
use crate::train::Record;
use plotters::coord::Shift;
use plotters::prelude::*;
use std::path::PathBuf;

#[derive(clap::Args, Debug)]
pub struct Args {
    /// A training run's metrics log (metrics.jsonl), or the run folder.
    pub log: PathBuf,
    /// Output image: .png or .svg.
    #[arg(short, long, default_value = "curves.png")]
    pub output: PathBuf,
}

type Series = Vec<(f64, f64)>;

struct Curves {
    ce: Series,
    term: Series,
    acc: Series,
    rollout: Series,
    held: Series,
    held_makespan: Series,
    greedy_success: Option<f64>,
    greedy_makespan: Option<f64>,
    rounds: f64,
    /// Option-critic rounds: critic MSEs, policy and termination losses, return.
    q1: Series,
    q2: Series,
    pol: Series,
    sterm: Series,
    ret: Series,
}

impl Curves {
    fn sac(&self) -> bool {
        !self.ret.is_empty()
    }
}

fn read(path: &PathBuf) -> anyhow::Result<Curves> {
    let path = if path.is_dir() { path.join(crate::train::METRICS) } else { path.clone() };
    let text = std::fs::read_to_string(&path).map_err(|e| InputError::new(&path, format!("cannot read: {e}")))?;
    let mut c = Curves {
        ce: vec![],
        term: vec![],
        acc: vec![],
        rollout: vec![],
        held: vec![],
        held_makespan: vec![],
        greedy_success: None,
        greedy_makespan: None,
        rounds: 1.0,
        q1: vec![],
        q2: vec![],
        pol: vec![],
        sterm: vec![],
        ret: vec![],
    };
    for (i, line) in text.lines().enumerate().filter(|(_, l)| !l.trim().is_empty()) {
        let r: Record = serde_json::from_str(line)
            .map_err(|e| InputError::new(&path, format!("line {}: not a metrics record: {e}", i + 1)))?;
        let x = r.round as f64;
        c.rounds = c.rounds.max(x);
        let v = |k: &str| r.values.get(k).and_then(|v| v.as_f64());
        match r.kind.as_str() {
            "round" => {
                if let (Some(a), Some(b), Some(acc), Some(s)) =
                    (v("loss_ce"), v("loss_termination"), v("train_accuracy"), v("rollout_success"))
                {
                    c.ce.push((x, a));
                    c.term.push((x, b));
                    c.acc.push((x, acc));
                    c.rollout.push((x, s));
                }
            }
            "eval" => {
                if let Some(s) = v("success") {
                    c.held.push((x, s));
                }
                if let Some(m) = v("makespan") {
                    c.held_makespan.push((x, m));
                }
            }
            "sac_round" => {
                if let Some(r) = v("return_per_episode") {
                    c.ret.push((x, r));
                }
                if let Some(s) = v("rollout_success") {
                    c.rollout.push((x, s));
                }
                if r.values.get("updates").and_then(|u| u.as_u64()).unwrap_or(0) > 0 {
                    if let (Some(a), Some(b)) = (v("loss_q1"), v("loss_q2")) {
                        c.q1.push((x, a));
                        c.q2.push((x, b));
                    }
                }
                if r.values.get("policy_updates").and_then(|u| u.as_u64()).unwrap_or(0) > 0 {
                    if let (Some(a), Some(b)) = (v("loss_policy"), v("loss_termination")) {
                        c.pol.push((x, a));
                        c.sterm.push((x, b));
                    }
                }
            }
            "eval_greedy" => {
                c.greedy_success = v("success");
                c.greedy_makespan = v("makespan");
            }
            _ => {}
        }
    }
    if c.ce.is_empty() && c.held.is_empty() && c.ret.is_empty() {
        return Err(InputError::new(&path, "no training rounds or evaluations in the log").into());
    }
    Ok(c)
}

fn panel<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    title: &str,
    xmax: f64,
    (ymin, ymax): (f64, f64),
    series: &[(&str, &Series, RGBColor)],
    hline: Option<(&str, f64, RGBColor)>,
) -> anyhow::Result<()>
where
    DB::ErrorType: 'static,
{
    let mut chart = ChartBuilder::on(area)
        .caption(title, ("sans-serif", 20))
        .margin(10)
        .x_label_area_size(35)
        .y_label_area_size(55)
        .build_cartesian_2d(0f64..xmax.max(1.0), ymin..ymax)
        .map_err(|e| anyhow::anyhow!("plot: {e}"))?;
    chart
        .configure_mesh()
        .x_desc("round")
        .label_style(("sans-serif", 14))
        .draw()
        .map_err(|e| anyhow::anyhow!("plot: {e}"))?;
    for (name, s, color) in series {
        let color = *color;
        chart
            .draw_series(LineSeries::new(s.iter().copied(), color.stroke_width(2)))
            .map_err(|e| anyhow::anyhow!("plot: {e}"))?
            .label(*name)
            .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 18, y)], color.stroke_width(2)));
        if s.len() < 30 {
            chart
                .draw_series(s.iter().map(|&p| Circle::new(p, 3, color.filled())))
                .map_err(|e| anyhow::anyhow!("plot: {e}"))?;
        }
    }
    if let Some((name, y, color)) = hline {
        chart
            .draw_series(LineSeries::new(vec![(0.0, y), (xmax.max(1.0), y)], color.stroke_width(1)))
            .map_err(|e| anyhow::anyhow!("plot: {e}"))?
            .label(name)
            .legend(move |(x, yy)| PathElement::new(vec![(x, yy), (x + 18, yy)], color));
    }
    chart
        .configure_series_labels()
        .background_style(WHITE.mix(0.8))
        .border_style(BLACK)
        .label_font(("sans-serif", 13))
        .draw()
        .map_err(|e| anyhow::anyhow!("plot: {e}"))?;
    Ok(())
}

fn draw<DB: DrawingBackend>(root: DrawingArea<DB, Shift>, c: &Curves) -> anyhow::Result<()>
where
    DB::ErrorType: 'static,
{
    root.fill(&WHITE).map_err(|e| anyhow::anyhow!("plot: {e}"))?;
    let areas = root.split_evenly((1, if c.sac() { 5 } else { 3 }));
    let mut at = 0;
    if c.sac() {
        let range = |ss: &[&Series]| {
            let (lo, hi) =
                ss.iter().flat_map(|s| s.iter().map(|p| p.1)).fold((0f64, 0.1f64), |(a, b), y| (a.min(y), b.max(y)));
            (lo - 0.05 * (hi - lo), hi + 0.05 * (hi - lo))
        };
        panel(
            &areas[0],
            "critic squared error",
            c.rounds,
            range(&[&c.q1, &c.q2]),
            &[("Q1", &c.q1, BLUE), ("Q2", &c.q2, RED)],
            None,
        )?;
        panel(
            &areas[1],
            "policy losses",
            c.rounds,
            range(&[&c.pol, &c.sterm]),
            &[("policy", &c.pol, BLUE), ("termination", &c.sterm, RED)],
            None,
        )?;
        panel(&areas[2], "return per episode", c.rounds, range(&[&c.ret]), &[("rollouts", &c.ret, BLUE)], None)?;
        at = 3;
    } else {
        let lmax = c.ce.iter().chain(&c.term).map(|p| p.1).fold(0.1, f64::max) * 1.1;
        panel(
            &areas[0],
            "imitation losses",
            c.rounds,
            (0.0, lmax),
            &[("slot cross-entropy", &c.ce, BLUE), ("termination BCE", &c.term, RED)],
            None,
        )?;
        at += 1;
    }
    let mut success: Vec<(&str, &Series, RGBColor)> = vec![
        ("held-out maps (learner)", &c.held, BLUE),
        (if c.sac() { "rollouts (sampled)" } else { "rollouts (mix)" }, &c.rollout, RGBColor(150, 150, 150)),
    ];
    if !c.acc.is_empty() {
        success.push(("train accuracy", &c.acc, GREEN));
    }
    panel(
        &areas[at],
        "success rate",
        c.rounds,
        (0.0, 1.05),
        &success,
        c.greedy_success.map(|g| ("greedy, held-out", g, RED)),
    )?;
    let mmax = c.held_makespan.iter().map(|p| p.1).chain(c.greedy_makespan).fold(1.0, f64::max) * 1.15;
    panel(
        &areas[at + 1],
        "held-out makespan (m, successful)",
        c.rounds,
        (0.0, mmax),
        &[("learner", &c.held_makespan, BLUE)],
        c.greedy_makespan.map(|g| ("greedy", g, RED)),
    )?;
    root.present().map_err(|e| anyhow::anyhow!("plot: {e}"))?;
    Ok(())
}

impl crate::viz::Figure for Curves {
    fn size(&self) -> (u32, u32) {
        (if self.sac() { 2500 } else { 1500 }, 450)
    }

    fn draw<DB: DrawingBackend>(&self, root: DrawingArea<DB, Shift>) -> anyhow::Result<()>
    where
        DB::ErrorType: 'static,
    {
        draw(root, self)
    }
}

pub fn run(args: Args) -> anyhow::Result<()> {
    crate::viz::check_image_path(&args.output)?;
    let c = read(&args.log)?;
    crate::viz::save(&c, &args.output)?;
    println!("wrote {}", args.output.display());
    Ok(())
}
