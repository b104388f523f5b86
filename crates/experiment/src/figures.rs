//! The figures of Motion2Vec (Figs. 1-5 of Tanwani et al., ICRA 2020, arXiv:2006.00545,
//! the experiments of Sec. IV) as PNG (plotters), drawn from saved results only:
//! embeddings (`m2v embed` format), prediction CSVs and `m2v eval` reports.
//!
//! - Fig. 1: t-SNE of test embeddings coloured by surgeme ([`tsne_png`]);
//! - Fig. 2: segmentation ribbons, ground truth against each sequence model ([`ribbons_png`]);
//! - Fig. 3: the normalised confusion matrix ([`confusion_png`]);
//! - Fig. 4: decoded against ground-truth positions per arm ([`pose_png`]);
//! - Fig. 5: accuracy against the labelled fraction ([`curve_png`]).
//!
//! Text needs a TrueType font: DejaVu Sans (Debian's `fonts-dejavu-core`, which
//! `scripts/setup.sh` installs) or the file `M2V_FONT` names.

use crate::error::{AtPath as _, ExperimentError, Result};
use crate::seqmodel::{Kind, load};
use m2v_data::classes::{ClassMap, Gesture};
use m2v_data::layout::Dataset;
use m2v_eval::score::{EvalReport, parse_predictions};
use m2v_eval::tsne::{TsneOptions, tsne};
use nalgebra::DMatrix;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};
use std::path::Path;

const FONT: &str = "sans-serif";

/// Registers the font once per process.
fn font() -> Result<()> {
    static DONE: std::sync::OnceLock<Result<(), String>> = std::sync::OnceLock::new();
    DONE.get_or_init(|| {
        let candidates: Vec<String> = std::env::var("M2V_FONT")
            .ok()
            .into_iter()
            .chain(
                [
                    "/usr/share/fonts/truetype/dejavu/DejaVuSans.ttf",
                    "/usr/share/fonts/TTF/DejaVuSans.ttf",
                    "/usr/share/fonts/dejavu/DejaVuSans.ttf",
                ]
                .map(String::from),
            )
            .collect();
        for c in &candidates {
            if let Ok(bytes) = std::fs::read(c) {
                let bytes: &'static [u8] = Box::leak(bytes.into_boxed_slice());
                return plotters::style::register_font(FONT, FontStyle::Normal, bytes)
                    .map_err(|_| format!("{c}: not a TrueType font"));
            }
        }
        Err(format!(
            "no font for the figures' text: tried {}; install fonts-dejavu-core (scripts/setup.sh does) or set M2V_FONT",
            candidates.join(", ")
        ))
    })
    .clone()
    .map_err(ExperimentError::Invalid)
}

/// A colour per class index (11 classes), distinguishable in print.
pub fn class_colour(c: usize) -> RGBColor {
    const P: [(u8, u8, u8); 12] = [
        (180, 180, 180),
        (31, 119, 180),
        (255, 127, 14),
        (44, 160, 44),
        (214, 39, 40),
        (148, 103, 189),
        (140, 86, 75),
        (227, 119, 194),
        (188, 189, 34),
        (23, 190, 207),
        (60, 60, 60),
        (250, 200, 80),
    ];
    let (r, g, b) = P[c % P.len()];
    RGBColor(r, g, b)
}

fn err<E: std::fmt::Debug>(path: &Path) -> impl FnOnce(E) -> ExperimentError + '_ {
    move |e| ExperimentError::Draw {
        path: path.display().to_string(),
        detail: format!("{e:?}"),
    }
}

/// Fig. 1: t-SNE of the test trials' embeddings in `embed` (every `stride`-th frame so
/// that at most `max_points` are drawn), coloured by ground-truth surgeme. Returns the
/// final KL divergence.
pub fn tsne_png(
    embed: &Path,
    ds: &Dataset,
    max_points: usize,
    title: &str,
    out: &Path,
) -> Result<f64> {
    font()?;
    let classes = ClassMap::suturing();
    let (_, test) = ds.paper_split();
    let mut rows: Vec<Vec<f64>> = Vec::new();
    let mut labels = Vec::new();
    let seqs: Vec<_> = test
        .iter()
        .filter(|n| embed.join(format!("{n}.npy")).is_file())
        .map(|n| load(embed, ds, n, &classes))
        .collect::<Result<_>>()?;
    let total: usize = seqs.iter().map(|s| s.y.len()).sum();
    if total == 0 {
        return Err(ExperimentError::Invalid(format!(
            "{}: no test embeddings",
            embed.display()
        )));
    }
    let stride = total.div_ceil(max_points.max(1)).max(1);
    let mut k = 0usize;
    for s in &seqs {
        for i in 0..s.y.len() {
            if k.is_multiple_of(stride) {
                rows.push(s.x.row(i).iter().copied().collect());
                labels.push(s.y[i]);
            }
            k += 1;
        }
    }
    let d = rows[0].len();
    let x = DMatrix::from_fn(rows.len(), d, |i, j| rows[i][j]);
    let t = tsne(&x, &TsneOptions::default());
    let y = &t.embedding;
    let (mut x0, mut x1, mut y0, mut y1) = (f64::MAX, f64::MIN, f64::MAX, f64::MIN);
    for i in 0..y.nrows() {
        x0 = x0.min(y[(i, 0)]);
        x1 = x1.max(y[(i, 0)]);
        y0 = y0.min(y[(i, 1)]);
        y1 = y1.max(y[(i, 1)]);
    }
    let root = BitMapBackend::new(out, (900, 800)).into_drawing_area();
    root.fill(&WHITE).map_err(err(out))?;
    let mut chart = ChartBuilder::on(&root)
        .caption(
            format!(
                "{title}: t-SNE of {} test frames (KL {:.3})",
                y.nrows(),
                t.kl_divergence
            ),
            (FONT, 22),
        )
        .margin(15)
        .x_label_area_size(20)
        .y_label_area_size(20)
        .build_cartesian_2d(x0..x1 + 0.3 * (x1 - x0), y0..y1) // room on the right for the legend
        .map_err(err(out))?;
    chart
        .configure_mesh()
        .disable_mesh()
        .draw()
        .map_err(err(out))?;
    for c in 0..classes.len() {
        let pts: Vec<(f64, f64)> = (0..y.nrows())
            .filter(|&i| labels[i] == c)
            .map(|i| (y[(i, 0)], y[(i, 1)]))
            .collect();
        if pts.is_empty() {
            continue;
        }
        let col = class_colour(c);
        chart
            .draw_series(pts.iter().map(|p| Circle::new(*p, 3, col.filled())))
            .map_err(err(out))?
            .label(classes.gestures[c].surgeme())
            .legend(move |(x, y)| Circle::new((x + 8, y), 4, col.filled()));
    }
    chart
        .configure_series_labels()
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK)
        .label_font((FONT, 14))
        .position(SeriesLabelPosition::UpperRight)
        .draw()
        .map_err(err(out))?;
    root.present().map_err(err(out))?;
    Ok(t.kl_divergence)
}

/// Fig. 2: ribbons, one row per labelling (ground truth first), a colour per surgeme.
pub fn ribbons_png(title: &str, rows: &[(String, Vec<usize>)], fps: f64, out: &Path) -> Result<()> {
    font()?;
    let classes = ClassMap::suturing();
    let n = rows.iter().map(|r| r.1.len()).max().unwrap_or(0);
    if n == 0 {
        return Err(ExperimentError::Invalid(format!(
            "{}: nothing to draw",
            out.display()
        )));
    }
    let h = 90 + 50 * rows.len() as u32 + 60;
    let root = BitMapBackend::new(out, (1200, h)).into_drawing_area();
    root.fill(&WHITE).map_err(err(out))?;
    let (area, legend) = root.split_vertically(h - 60);
    let mut chart = ChartBuilder::on(&area)
        .caption(title, (FONT, 22))
        .margin(10)
        .x_label_area_size(30)
        .y_label_area_size(90)
        .build_cartesian_2d(0.0..n as f64 / fps, 0.0..rows.len() as f64)
        .map_err(err(out))?;
    let names: Vec<String> = rows.iter().map(|r| r.0.clone()).collect();
    let count = rows.len();
    chart
        .configure_mesh()
        .disable_mesh()
        .x_desc("time (s)")
        .y_labels(count * 2 + 1)
        .y_label_formatter(&|v| {
            let i = v.floor() as usize;
            if (v - v.floor() - 0.5).abs() < 0.3 && i < count {
                names[count - 1 - i].clone()
            } else {
                String::new()
            }
        })
        .label_style((FONT, 14))
        .draw()
        .map_err(err(out))?;
    for (ri, (_, labels)) in rows.iter().enumerate() {
        let yb = (rows.len() - 1 - ri) as f64 + 0.1;
        let mut start = 0;
        for i in 1..=labels.len() {
            if i == labels.len() || labels[i] != labels[start] {
                let c = class_colour(labels[start]);
                chart
                    .draw_series(std::iter::once(Rectangle::new(
                        [(start as f64 / fps, yb), (i as f64 / fps, yb + 0.8)],
                        c.filled(),
                    )))
                    .map_err(err(out))?;
                start = i;
            }
        }
    }
    let w = 1200 / classes.len() as i32;
    for (c, g) in classes.gestures.iter().enumerate() {
        let x = 10 + w * c as i32;
        legend
            .draw(&Rectangle::new(
                [(x, 15), (x + 14, 29)],
                class_colour(c).filled(),
            ))
            .map_err(err(out))?;
        legend
            .draw(&Text::new(
                g.surgeme().to_string(),
                (x + 18, 15),
                (FONT, 12),
            ))
            .map_err(err(out))?;
    }
    root.present().map_err(err(out))?;
    Ok(())
}

/// Fig. 3: the confusion matrix of an `m2v eval` report, rows normalised to 1.
pub fn confusion_png(r: &EvalReport, title: &str, out: &Path) -> Result<()> {
    font()?;
    let (labels, counts) = &r.confusion;
    let k = labels.len();
    if k == 0 {
        return Err(ExperimentError::Invalid(format!(
            "{}: empty confusion matrix",
            out.display()
        )));
    }
    let names: Vec<String> = labels
        .iter()
        .map(|l| Gesture::from_code(l).map_or_else(|| l.clone(), |g| g.surgeme().to_owned()))
        .collect();
    let (left, top, size) = (120i32, 50i32, 680i32);
    let cellpx = size / k as i32;
    let root = BitMapBackend::new(
        out,
        (
            left as u32 + size as u32 + 40,
            top as u32 + size as u32 + 130,
        ),
    )
    .into_drawing_area();
    root.fill(&WHITE).map_err(err(out))?;
    root.draw(&Text::new(title.to_owned(), (10, 12), (FONT, 22)))
        .map_err(err(out))?;
    fn style(c: &'static RGBColor, pos: Pos) -> TextStyle<'static> {
        TextStyle::from((FONT, 13).into_font()).color(c).pos(pos)
    }
    for (t, row) in counts.iter().enumerate() {
        let sum: usize = row.iter().sum();
        let y = top + cellpx * t as i32;
        root.draw(&Text::new(
            names[t].clone(),
            (left - 6, y + cellpx / 2),
            style(&BLACK, Pos::new(HPos::Right, VPos::Center)),
        ))
        .map_err(err(out))?;
        for (p, &n) in row.iter().enumerate() {
            let v = if sum == 0 { 0.0 } else { n as f64 / sum as f64 };
            let shade = (255.0 * (1.0 - v)) as u8;
            let x = left + cellpx * p as i32;
            root.draw(&Rectangle::new(
                [(x, y), (x + cellpx, y + cellpx)],
                RGBColor(shade, shade, 255).filled(),
            ))
            .map_err(err(out))?;
            if v >= 0.005 {
                let col: &'static RGBColor = if v > 0.5 { &WHITE } else { &BLACK };
                root.draw(&Text::new(
                    format!("{v:.2}"),
                    (x + cellpx / 2, y + cellpx / 2),
                    style(col, Pos::new(HPos::Center, VPos::Center)),
                ))
                .map_err(err(out))?;
            }
        }
    }
    root.draw(&Rectangle::new(
        [
            (left, top),
            (left + cellpx * k as i32, top + cellpx * k as i32),
        ],
        BLACK.stroke_width(1),
    ))
    .map_err(err(out))?;
    let bottom = top + cellpx * k as i32;
    for (p, name) in names.iter().enumerate() {
        root.draw(&Text::new(
            name.clone(),
            (left + cellpx * p as i32 + cellpx / 2 - 6, bottom + 6),
            TextStyle::from((FONT, 13).into_font().transform(FontTransform::Rotate90))
                .color(&BLACK),
        ))
        .map_err(err(out))?;
    }
    root.draw(&Text::new(
        "rows: ground truth, columns: predicted (each row sums to 1)".to_owned(),
        (left, bottom + 110),
        (FONT, 14),
    ))
    .map_err(err(out))?;
    root.present().map_err(err(out))?;
    Ok(())
}

/// Fig. 4: position traces of one trial, x/y/z per arm: ground truth and each decoded
/// series (`series[i] = (name, per frame [[x, y, z]; 2] in cm)`), against time.
pub fn pose_png(
    title: &str,
    time_s: &[f64],
    series: &[(String, Vec<[[f64; 3]; 2]>)],
    out: &Path,
) -> Result<()> {
    font()?;
    let root = BitMapBackend::new(out, (1200, 900)).into_drawing_area();
    root.fill(&WHITE).map_err(err(out))?;
    let (top, body) = root.split_vertically(40);
    top.draw(&Text::new(title.to_owned(), (10, 10), (FONT, 22)))
        .map_err(err(out))?;
    let panels = body.split_evenly((3, 2));
    let colours = [BLUE, RGBColor(0, 150, 0), RED, RGBColor(150, 0, 150)];
    let t1 = time_s.last().copied().unwrap_or(1.0);
    for (pi, panel) in panels.iter().enumerate() {
        let (axis, arm) = (pi / 2, pi % 2);
        let vals = series
            .iter()
            .flat_map(|(_, s)| s.iter().map(move |f| f[arm][axis]));
        let (lo, hi) = vals.fold((f64::MAX, f64::MIN), |(a, b), v| (a.min(v), b.max(v)));
        let pad = ((hi - lo) * 0.05).max(0.1);
        let mut chart = ChartBuilder::on(panel)
            .caption(
                format!("PSM{} {}", arm + 1, ["x", "y", "z"][axis]),
                (FONT, 16),
            )
            .margin(8)
            .x_label_area_size(25)
            .y_label_area_size(45)
            .build_cartesian_2d(0.0..t1, lo - pad..hi + pad)
            .map_err(err(out))?;
        chart
            .configure_mesh()
            .x_desc("time (s)")
            .y_desc("cm")
            .label_style((FONT, 11))
            .draw()
            .map_err(err(out))?;
        for (si, (name, s)) in series.iter().enumerate() {
            let col = colours[si % colours.len()];
            let drawn = chart
                .draw_series(LineSeries::new(
                    time_s.iter().zip(s).map(|(t, f)| (*t, f[arm][axis])),
                    col.stroke_width(if si == 0 { 2 } else { 1 }),
                ))
                .map_err(err(out))?;
            if pi == 0 {
                drawn
                    .label(name.clone())
                    .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 16, y)], col));
            }
        }
        if pi == 0 {
            chart
                .configure_series_labels()
                .background_style(WHITE.mix(0.85))
                .border_style(BLACK)
                .label_font((FONT, 12))
                .draw()
                .map_err(err(out))?;
        }
    }
    root.present().map_err(err(out))?;
    Ok(())
}

/// Fig. 5: accuracy against the labelled fraction, one line per method.
pub fn curve_png(title: &str, series: &[(String, Vec<(f64, f64)>)], out: &Path) -> Result<()> {
    font()?;
    let root = BitMapBackend::new(out, (900, 650)).into_drawing_area();
    root.fill(&WHITE).map_err(err(out))?;
    let lo = series
        .iter()
        .flat_map(|s| s.1.iter().map(|p| p.1))
        .fold(1.0f64, f64::min);
    let mut chart = ChartBuilder::on(&root)
        .caption(title, (FONT, 22))
        .margin(15)
        .x_label_area_size(40)
        .y_label_area_size(55)
        .build_cartesian_2d(0.0..1.02, (lo - 0.05).max(0.0)..1.0)
        .map_err(err(out))?;
    chart
        .configure_mesh()
        .x_desc("fraction of labelled training demonstrations")
        .y_desc("test frame accuracy")
        .label_style((FONT, 13))
        .draw()
        .map_err(err(out))?;
    let colours = [
        RED,
        BLUE,
        RGBColor(0, 150, 0),
        RGBColor(200, 120, 0),
        RGBColor(120, 0, 160),
    ];
    for (i, (name, pts)) in series.iter().enumerate() {
        let col = colours[i % colours.len()];
        chart
            .draw_series(LineSeries::new(pts.iter().copied(), col.stroke_width(2)))
            .map_err(err(out))?
            .label(name.clone())
            .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 16, y)], col.stroke_width(2)));
        chart
            .draw_series(pts.iter().map(|p| Circle::new(*p, 4, col.filled())))
            .map_err(err(out))?;
    }
    chart
        .configure_series_labels()
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK)
        .label_font((FONT, 14))
        .position(SeriesLabelPosition::LowerRight)
        .draw()
        .map_err(err(out))?;
    root.present().map_err(err(out))?;
    Ok(())
}

/// Reads a prediction CSV's labels as class indices.
pub fn csv_labels(path: &Path) -> Result<Vec<usize>> {
    let classes = ClassMap::suturing();
    let text = std::fs::read_to_string(path).at(path)?;
    let p = parse_predictions(&text, &path.display().to_string(), &classes)?;
    p.labels
        .iter()
        .map(|g| {
            classes.index(*g).ok_or_else(|| ExperimentError::Store {
                path: path.display().to_string(),
                detail: format!("{} is not a class", g.code()),
            })
        })
        .collect()
}

/// Table I's figures from one cell directory (`cells/m2v/seed0`): Fig. 1 (t-SNE of its
/// embedding), Fig. 2 (ribbons of the first test trial, every column), Fig. 3 (the RNN
/// column's confusion matrix, or the last column's without an RNN).
pub fn table1_figures(
    ds: &Dataset,
    cell: &Path,
    label: &str,
    columns: &[Kind],
    figs: &Path,
) -> Result<()> {
    let embed = cell.join("embed");
    tsne_png(&embed, ds, 1500, label, &figs.join("fig1_tsne.png"))?;
    let (_, test) = ds.paper_split();
    let Some(trial) = test.first() else {
        return Err(ExperimentError::Invalid("no test trial".to_string()));
    };
    let classes = ClassMap::suturing();
    let truth = load(&embed, ds, trial, &classes)?;
    let index = m2v_model::embed_dir::EmbedDir::new(&embed).read_index()?;
    let fps = index.fps;
    let mut rows = vec![("ground truth".to_owned(), truth.y)];
    for k in columns {
        let p = cell
            .join(format!("pred-{}", k.name()))
            .join(format!("{trial}.csv"));
        rows.push((k.name().to_uppercase(), csv_labels(&p)?));
    }
    ribbons_png(
        &format!("{trial}: {label} embedding, each sequence model against the ground truth"),
        &rows,
        fps,
        &figs.join("fig2_ribbons.png"),
    )?;
    let col = if columns.contains(&Kind::Rnn) {
        Kind::Rnn
    } else {
        columns.last().copied().unwrap_or(Kind::Rnn)
    };
    let path = cell.join(format!("{}.json", col.name()));
    let r: EvalReport =
        serde_json::from_str(&std::fs::read_to_string(&path).at(&path)?).at(&path)?;
    confusion_png(
        &r,
        &format!(
            "{label} + {}, normalised confusion (accuracy {:.3})",
            col.name().to_uppercase(),
            r.accuracy
        ),
        &figs.join("fig3_confusion.png"),
    )
}
