//! A picture of one physics run: the world (truth, with what the prior got wrong marked), every
//! robot's path with its start and target, where contacts, standstills and deadlocks happened,
//! and the team's final belief.

use super::{palette, perr, Figure};
use crate::episode::PhysicsEpisode;
use crate::map::{codes, Grid};
use crate::validate::kpi::{Event, Trace};
use crate::world::{Bounds, Pose2, Rect};
use plotters::coord::Shift;
use plotters::prelude::*;

/// Teams up to this size get a legend line per robot.
const LEGEND_ROBOTS_MAX: usize = 12;

/// Everything the picture shows, copied out of a finished run.
pub struct RunPicture {
    pub title: String,
    pub bounds: Bounds,
    pub truth: Vec<Rect>,
    pub prior: Vec<Rect>,
    /// The team's observed map at the end (cell codes of [`Grid`]), its origin (centre of cell
    /// (0, 0)) and cell size.
    pub belief: (Grid, f64, f64, f64),
    pub robots: Vec<(String, Pose2, Option<(f64, f64)>)>,
    pub traces: Vec<Trace>,
    pub events: Vec<Event>,
    /// The team's graph at the end: nodes where they stand, and edges.
    pub graph: (Vec<(f64, f64)>, Vec<((f64, f64), (f64, f64))>),
}

impl RunPicture {
    pub fn of(ep: &PhysicsEpisode, title: String, traces: Vec<Trace>, events: Vec<Event>) -> Self {
        let w = &ep.scenario.world;
        let m = &ep.belief.maps;
        RunPicture {
            title,
            bounds: w.bounds,
            truth: w.truth().copied().collect(),
            prior: w.prior.clone(),
            belief: (m.current.clone(), m.origin_x, m.origin_y, m.cell_size),
            robots: ep.scenario.scenario.robots.iter().map(|r| (r.name.clone(), r.start, r.target)).collect(),
            traces,
            events,
            graph: {
                let g = &ep.belief.combined;
                let keys = g.ordered();
                let nodes = keys.iter().map(|&k| g.pos(k)).collect();
                let edges = keys
                    .iter()
                    .flat_map(|&a| {
                        g.neighbors(a)
                            .unwrap_or(&[])
                            .iter()
                            .filter(move |&&b| b > a)
                            .map(move |&b| (g.pos(a), g.pos(b)))
                    })
                    .collect();
                (nodes, edges)
            },
        }
    }
}

fn same(a: &Rect, b: &Rect) -> bool {
    (a.cx - b.cx).abs() < 1e-6
        && (a.cy - b.cy).abs() < 1e-6
        && (a.size_x - b.size_x).abs() < 1e-6
        && (a.size_y - b.size_y).abs() < 1e-6
        && (a.yaw - b.yaw).abs() < 1e-9
}

fn poly(r: &Rect) -> Vec<(f64, f64)> {
    r.corners().to_vec()
}

impl RunPicture {
    fn panel_world<DB: DrawingBackend>(&self, area: &DrawingArea<DB, Shift>) -> anyhow::Result<()>
    where
        DB::ErrorType: 'static,
    {
        let b = &self.bounds;
        let mut chart = ChartBuilder::on(area)
            .caption(&self.title, ("sans-serif", 18))
            .margin(8)
            .x_label_area_size(30)
            .y_label_area_size(40)
            .build_cartesian_2d(b.min_x..b.max_x, b.min_y..b.max_y)
            .map_err(perr)?;
        chart
            .configure_mesh()
            .disable_mesh()
            .x_desc("x (m)")
            .y_desc("y (m)")
            .label_style(("sans-serif", 12))
            .draw()
            .map_err(perr)?;
        let grey = RGBColor(120, 120, 120);
        let added: Vec<&Rect> = self.truth.iter().filter(|t| !self.prior.iter().any(|p| same(p, t))).collect();
        let gone: Vec<&Rect> = self.prior.iter().filter(|p| !self.truth.iter().any(|t| same(p, t))).collect();
        chart
            .draw_series(
                self.truth
                    .iter()
                    .filter(|t| !added.iter().any(|a| same(a, t)))
                    .map(|r| Polygon::new(poly(r), grey.filled())),
            )
            .map_err(perr)?
            .label("shelf (truth = prior)")
            .legend(move |(x, y)| Rectangle::new([(x, y - 5), (x + 12, y + 5)], grey.filled()));
        let orange = RGBColor(240, 140, 0);
        chart
            .draw_series(added.iter().map(|r| Polygon::new(poly(r), orange.filled())))
            .map_err(perr)?
            .label("not in the prior")
            .legend(move |(x, y)| Rectangle::new([(x, y - 5), (x + 12, y + 5)], orange.filled()));
        let red = RGBColor(200, 0, 0);
        chart
            .draw_series(gone.iter().map(|r| {
                let mut p = poly(r);
                p.push(p[0]);
                PathElement::new(p, red.stroke_width(1))
            }))
            .map_err(perr)?
            .label("in the prior only")
            .legend(move |(x, y)| Rectangle::new([(x, y - 5), (x + 12, y + 5)], red.stroke_width(1)));
        // A legend line per robot up to a dozen; a fleet gets one line (it would cover the map).
        let per_robot = self.robots.len() <= LEGEND_ROBOTS_MAX;
        if !per_robot {
            let c = palette(0);
            chart
                .draw_series(std::iter::empty::<PathElement<(f64, f64)>>())
                .map_err(perr)?
                .label(format!("{} robots: paths, one colour per robot (dot: start, cross: target)", self.robots.len()))
                .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 14, y)], c.stroke_width(2)));
        }
        for (i, ((name, start, target), tr)) in self.robots.iter().zip(&self.traces).enumerate() {
            let c = palette(i);
            let mut pts = vec![(start.x, start.y)];
            pts.extend(tr.points.iter().copied());
            let series = chart.draw_series(std::iter::once(PathElement::new(pts, c.stroke_width(2)))).map_err(perr)?;
            if per_robot {
                series
                    .label(name.as_str())
                    .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 14, y)], c.stroke_width(2)));
            }
            chart.draw_series(std::iter::once(Circle::new((start.x, start.y), 5, c.filled()))).map_err(perr)?;
            if let Some((tx, ty)) = target {
                chart.draw_series(std::iter::once(Cross::new((*tx, *ty), 7, c.stroke_width(3)))).map_err(perr)?;
            }
        }
        let events = &self.events;
        let mark = |kind: &'static str| events.iter().filter(move |e| e.kind == kind);
        let magenta = RGBColor(200, 0, 200);
        let yellow = RGBColor(230, 190, 0);
        chart
            .draw_series(
                mark("shelf_contact")
                    .chain(mark("robot_contact"))
                    .map(|e| Cross::new((e.x, e.y), 6, red.stroke_width(2))),
            )
            .map_err(perr)?
            .label("contact")
            .legend(move |(x, y)| Cross::new((x + 6, y), 5, red.stroke_width(2)));
        chart
            .draw_series(mark("standstill").map(|e| {
                let r = (4.0 + e.duration.unwrap_or(0.0).sqrt() * 1.5).min(25.0) as i32;
                Circle::new((e.x, e.y), r, yellow.stroke_width(2))
            }))
            .map_err(perr)?
            .label("standstill (size ~ duration)")
            .legend(move |(x, y)| Circle::new((x + 6, y), 5, yellow.stroke_width(2)));
        chart
            .draw_series(mark("deadlock").map(|e| TriangleMarker::new((e.x, e.y), 8, magenta.filled())))
            .map_err(perr)?
            .label("deadlock")
            .legend(move |(x, y)| TriangleMarker::new((x + 6, y), 5, magenta.filled()));
        chart
            .configure_series_labels()
            .position(SeriesLabelPosition::UpperRight)
            .background_style(WHITE.mix(0.85))
            .border_style(BLACK)
            .label_font(("sans-serif", 11))
            .draw()
            .map_err(perr)?;
        Ok(())
    }

    fn panel_belief<DB: DrawingBackend>(&self, area: &DrawingArea<DB, Shift>) -> anyhow::Result<()>
    where
        DB::ErrorType: 'static,
    {
        let b = &self.bounds;
        let mut chart = ChartBuilder::on(area)
            .caption("team belief and graph at the end (observed cells; nodes where they stand)", ("sans-serif", 18))
            .margin(8)
            .x_label_area_size(30)
            .y_label_area_size(40)
            .build_cartesian_2d(b.min_x..b.max_x, b.min_y..b.max_y)
            .map_err(perr)?;
        chart.configure_mesh().disable_mesh().x_desc("x (m)").label_style(("sans-serif", 12)).draw().map_err(perr)?;
        let (g, ox, oy, cs) = &self.belief;
        let colour = |v: u8| match v {
            codes::FREE => RGBColor(255, 255, 255),
            codes::OCCUPIED => RGBColor(20, 20, 20),
            _ => RGBColor(200, 200, 200),
        };
        // Runs of equal cells along a row become one rectangle.
        let mut rects = Vec::new();
        for row in 0..g.height {
            let mut col = 0;
            while col < g.width {
                let v = g.get(col, row);
                let start = col;
                while col < g.width && g.get(col, row) == v {
                    col += 1;
                }
                let x0 = ox + (start as f64 - 0.5) * cs;
                let x1 = ox + (col as f64 - 0.5) * cs;
                let y0 = oy + (row as f64 - 0.5) * cs;
                rects.push(Rectangle::new([(x0, y0), (x1, y0 + cs)], colour(v).filled()));
            }
        }
        chart.draw_series(rects).map_err(perr)?;
        let blue = RGBColor(60, 110, 200);
        chart
            .draw_series(
                self.graph.1.iter().map(|&(a, b)| PathElement::new(vec![a, b], blue.mix(0.35).stroke_width(1))),
            )
            .map_err(perr)?;
        chart.draw_series(self.graph.0.iter().map(|&p| Circle::new(p, 2, blue.filled()))).map_err(perr)?;
        for (i, tr) in self.traces.iter().enumerate() {
            let c = palette(i);
            chart
                .draw_series(std::iter::once(PathElement::new(tr.points.clone(), c.mix(0.6).stroke_width(1))))
                .map_err(perr)?;
        }
        Ok(())
    }
}

impl Figure for RunPicture {
    fn size(&self) -> (u32, u32) {
        let aspect = (self.bounds.max_y - self.bounds.min_y) / (self.bounds.max_x - self.bounds.min_x).max(1e-9);
        let w = 900u32;
        let h = ((w as f64 - 50.0) * aspect + 70.0).clamp(250.0, 1400.0) as u32;
        (2 * w, h)
    }

    fn draw<DB: DrawingBackend>(&self, root: DrawingArea<DB, Shift>) -> anyhow::Result<()>
    where
        DB::ErrorType: 'static,
    {
        root.fill(&WHITE).map_err(perr)?;
        let halves = root.split_evenly((1, 2));
        self.panel_world(&halves[0])?;
        self.panel_belief(&halves[1])?;
        root.present().map_err(perr)?;
        Ok(())
    }
}
