//! The learned and tabulated choosers of the graded study: what the train measures,
//! (v, a_g,max, roughness index) of the reference run, and the prescribed a_rst, to a setting
//! of the gain box (`docs/model.md` 5.10).
//!
//! The inputs are x = (v km/h, ln a_g,max, ln roughness index, a_rst): the two measured
//! accelerations span 25x and more, so their logarithms. The models:
//! - `graded-bpn`, the paper's BPN (Eq. 23-25: 16 sigmoid hidden neurons, eta 0.95,
//!   alpha 0.5, the noise factor, 1000 pattern cycles) on min-max-scaled x, regressing the
//!   target setting's joint coordinates ([`Setting::coordinates`], min-max-scaled into
//!   [0.1, 0.9]);
//! - `graded-mlp`: the MLP (GELU 64-64, Adam) on standardised data, the same regression;
//! - `graded-surrogate`: a forward MLP from (x without a_rst, the coordinates) to
//!   (ln a_v,max, the gap excursion, ln(v_rms_dev + 0.1 V)) of every database passage, and the
//!   target rule of [`super::choice::target`] applied to its predictions over the box, a
//!   setting counting as robust when its predicted excursion plus the conformal margin of
//!   [`super::risk`] stays inside the band;
//! - `graded-table`: the database's own target of the nearest database case in
//!   ((v - v_c) / 50 km/h, (ln ri - ln ri_c) / 0.25): the tabulated schedule.
//!
//! The regressions' outputs are projected onto the box: the law whose flag is nearer, then the
//! nearest setting of that law in its unit coordinates; a learned method never applies a
//! setting the database has not run.

use burn::module::Module;
use burn::tensor::Device;
use serde::Serialize;

use super::choice::{group_key, target, Table};
use super::database::Features;
use super::{Setting, COORDINATES};
use crate::studies::paper::nn::bpn::{pattern_fit_dims, BpnConfig, BpnNet};
use crate::studies::paper::nn::mlp::{train_regression, MlpConfig, MlpNet};
use crate::studies::paper::nn::{self, NnError, Normaliser, Scaling};
use maglev_env::outcome::GAP_BAND;

/// Inputs of the inverse models.
const INPUTS: usize = 4;
/// Inputs of the forward surrogate: three features and the coordinates.
const FORWARD_INPUTS: usize = 3 + COORDINATES;
/// Outputs of the forward surrogate: ln a_v,max, excursion, ln(v_rms_dev + 0.1).
const FORWARD_OUTPUTS: usize = 3;

/// One query: a case's speed and features and the prescribed acceleration.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Query {
    /// Speed v (km/h).
    pub speed_kmh: f64,
    /// The reference run's features.
    pub features: Features,
    /// Prescribed a_rst (m/s²).
    pub a_rst: f64,
}

impl Query {
    fn inputs(&self) -> [f64; INPUTS] {
        [
            self.speed_kmh,
            self.features.a_g_max.max(1e-9).ln(),
            self.features.roughness_index.max(1e-9).ln(),
            self.a_rst,
        ]
    }
}

/// The four choosers.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum ChooserKind {
    /// The paper's BPN.
    Bpn,
    /// The MLP.
    Mlp,
    /// The forward surrogate with the target rule.
    Surrogate,
    /// The database's nearest case.
    Table,
}

impl ChooserKind {
    /// Every chooser, in report order.
    pub const ALL: [ChooserKind; 4] = [
        ChooserKind::Bpn,
        ChooserKind::Mlp,
        ChooserKind::Surrogate,
        ChooserKind::Table,
    ];

    /// The method name in tables.
    pub fn name(self) -> &'static str {
        match self {
            ChooserKind::Bpn => "graded-bpn",
            ChooserKind::Mlp => "graded-mlp",
            ChooserKind::Surrogate => "graded-surrogate",
            ChooserKind::Table => "graded-table",
        }
    }
}

enum Net {
    Bpn(Box<BpnNet>),
    Mlp(MlpNet),
}

/// A trained chooser.
pub struct Chooser {
    kind: ChooserKind,
    gain_box: Vec<Setting>,
    input: Option<Normaliser>,
    output: Option<Normaliser>,
    net: Option<Net>,
    database: Option<Table>,
    /// The static voltage R0 i0 (V), the scale of control in the target's cost.
    v_nominal: f64,
    /// The surrogate's margin on its predicted gap excursion (fraction of h0): a setting is
    /// safe when the prediction plus this stays below the band's half-width. Infinite until
    /// [`Chooser::with_margin`] sets the calibrated one ([`super::risk::calibrate`]), so an
    /// uncalibrated surrogate trusts no setting and takes the least predicted excursion.
    margin: f64,
    /// The final training loss (the model's own measure; NaN for the table).
    pub final_loss: f64,
}

/// The inverse models' training set: per (speed, level) group and a_rst, the target's
/// coordinates for every seed's features.
fn inverse_samples(
    table: &Table,
    gain_box: &[Setting],
    a_rst: &[f64],
) -> (Vec<[f64; INPUTS]>, Vec<[f64; COORDINATES]>) {
    let (mut x, mut y) = (Vec::new(), Vec::new());
    for cases in table.groups().values() {
        for &a in a_rst {
            let t = gain_box[target(table, cases, a)].coordinates();
            for &c in cases {
                let q = Query {
                    speed_kmh: table.cases[c].speed_kmh,
                    features: table.features[c],
                    a_rst: a,
                };
                x.push(q.inputs());
                y.push(t);
            }
        }
    }
    (x, y)
}

/// The forward surrogate's inputs for a case's features and a setting.
fn forward_inputs(speed_kmh: f64, f: &Features, s: &Setting) -> [f64; FORWARD_INPUTS] {
    let q = Query {
        speed_kmh,
        features: *f,
        a_rst: 0.0,
    }
    .inputs();
    let c = s.coordinates();
    let mut out = [0.0; FORWARD_INPUTS];
    out[..3].copy_from_slice(&q[..3]);
    out[3..].copy_from_slice(&c);
    out
}

/// The forward surrogate's targets for an outcome: ln a_v,max (clipped to [1e-3, 10] m/s²;
/// a lost passage counts 10), the excursion (clipped to 1.2), ln(v_rms_dev + 0.1 V) (a lost
/// passage: ln 100).
fn forward_targets(o: &super::database::Outcome) -> [f64; FORWARD_OUTPUTS] {
    if o.status != maglev_env::Status::Ok {
        return [10f64.ln(), target_excursion(o), 100f64.ln()];
    }
    [
        o.a_v_max.clamp(1e-3, 10.0).ln(),
        target_excursion(o),
        (o.v_rms_dev + 0.1).ln(),
    ]
}

/// The excursion the surrogate learns for an outcome: |h / h0 - 1| clipped to 1.2 h0, and 1.2
/// for a passage that did not end ok (both beyond the band's 0.7).
pub fn target_excursion(o: &super::database::Outcome) -> f64 {
    if o.status != maglev_env::Status::Ok {
        1.2
    } else {
        o.excursion().min(1.2)
    }
}

fn flat<const D: usize>(n: &Normaliser, rows: &[[f64; D]]) -> Vec<f32> {
    n.transform_flat(rows)
}

fn predict(net: &Net, input: &Normaliser, output: &Normaliser, rows: &[Vec<f64>]) -> Vec<Vec<f64>> {
    if rows.is_empty() {
        return Vec::new();
    }
    let device: Device = nn::device();
    let d = rows[0].len();
    let x = nn::tensor2(input.transform_flat(rows), rows.len(), d, &device);
    let y = match net {
        Net::Bpn(b) => b.forward(x),
        Net::Mlp(m) => m.forward(x),
    };
    nn::to_vec(y)
        .chunks(output.dim().max(1))
        .map(|o| output.inverse(o))
        .collect()
}

/// The setting of `gain_box` nearest to the coordinates `p`: the law of the nearer flag, then
/// the nearest unit coordinates of that law.
pub fn project(gain_box: &[Setting], p: &[f64]) -> usize {
    let lqr = p[0] > 0.5;
    let range = if lqr { 4..7 } else { 1..4 };
    let mut best = (0, f64::INFINITY);
    for (i, s) in gain_box.iter().enumerate() {
        if (s.law == maglev_env::ControlLaw::Lqr) != lqr {
            continue;
        }
        let c = s.coordinates();
        let d: f64 = range.clone().map(|j| (c[j] - p[j]).powi(2)).sum();
        if d < best.1 {
            best = (i, d);
        }
    }
    best.0
}

impl Chooser {
    /// Train `kind` on the database `table` (whose settings are `gain_box`) for the
    /// prescribed accelerations `a_rst`; `epochs` overrides the model's own cycles.
    pub fn train(
        kind: ChooserKind,
        table: &Table,
        gain_box: &[Setting],
        a_rst: &[f64],
        epochs: Option<usize>,
        seed: u64,
    ) -> Result<Chooser, NnError> {
        let mut out = Chooser {
            kind,
            gain_box: gain_box.to_vec(),
            input: None,
            output: None,
            net: None,
            database: None,
            v_nominal: table.v_nominal,
            margin: f64::INFINITY,
            final_loss: f64::NAN,
        };
        match kind {
            ChooserKind::Table => out.database = Some(table.clone()),
            ChooserKind::Bpn => {
                let (x, y) = inverse_samples(table, gain_box, a_rst);
                let input = Normaliser::fit(&x, Scaling::MinMax { lo: 0.0, hi: 1.0 })?;
                let output = Normaliser::fit(&y, Scaling::MinMax { lo: 0.1, hi: 0.9 })?;
                let config = BpnConfig::new()
                    .with_seed(seed)
                    .with_epochs(epochs.unwrap_or(1000));
                let (net, _, history) = pattern_fit_dims(
                    &config,
                    &flat(&input, &x),
                    &flat(&output, &y),
                    x.len(),
                    (INPUTS, COORDINATES),
                );
                out.final_loss = history.last().copied().unwrap_or(f64::NAN);
                (out.input, out.output, out.net) =
                    (Some(input), Some(output), Some(Net::Bpn(Box::new(net))));
            }
            ChooserKind::Mlp | ChooserKind::Surrogate => {
                let (x, y): (Vec<Vec<f64>>, Vec<Vec<f64>>) = if kind == ChooserKind::Mlp {
                    let (x, y) = inverse_samples(table, gain_box, a_rst);
                    (
                        x.iter().map(|r| r.to_vec()).collect(),
                        y.iter().map(|r| r.to_vec()).collect(),
                    )
                } else {
                    let mut x = Vec::new();
                    let mut y = Vec::new();
                    for (c, case) in table.cases.iter().enumerate() {
                        for (s, setting) in gain_box.iter().enumerate() {
                            let f = &table.features[c];
                            x.push(forward_inputs(case.speed_kmh, f, setting).to_vec());
                            y.push(forward_targets(table.at(c, s)).to_vec());
                        }
                    }
                    (x, y)
                };
                if x.is_empty() {
                    return Err(NnError::InvalidInput("an empty graded database".into()));
                }
                let input = Normaliser::fit(&x, Scaling::Standard)?;
                let output = Normaliser::fit(&y, Scaling::Standard)?;
                let config = MlpConfig::new()
                    .with_seed(seed)
                    .with_epochs(epochs.unwrap_or(if kind == ChooserKind::Mlp { 400 } else { 60 }))
                    .with_batch_size(if kind == ChooserKind::Mlp { 64 } else { 128 });
                let device = nn::train_device();
                let (d_in, d_out) = (x[0].len(), y[0].len());
                let net = MlpNet::init(d_in, &config.hidden, d_out, config.seed, &device);
                let (xf, yf) = (input.transform_flat(&x), output.transform_flat(&y));
                let (net, history) = train_regression(net, &xf, &yf, d_in, d_out, &config, &device);
                out.final_loss = history.last().copied().unwrap_or(f64::NAN);
                (out.input, out.output, out.net) = (Some(input), Some(output), Some(Net::Mlp(net)));
            }
        }
        Ok(out)
    }

    /// The forward surrogate's predictions (ln a_v,max, excursion, ln(v_rms_dev + 0.1 V)) of
    /// every setting of the box for each query, query-major (`queries.len()` x the box);
    /// `None` for the other choosers.
    pub fn forward(&self, queries: &[Query]) -> Option<Vec<Vec<f64>>> {
        let (ChooserKind::Surrogate, Some(net), Some(input), Some(output)) =
            (self.kind, &self.net, &self.input, &self.output)
        else {
            return None;
        };
        let rows: Vec<Vec<f64>> = queries
            .iter()
            .flat_map(|q| {
                self.gain_box
                    .iter()
                    .map(|s| forward_inputs(q.speed_kmh, &q.features, s).to_vec())
            })
            .collect();
        Some(predict(net, input, output, &rows))
    }

    /// The surrogate with its calibrated excursion margin `margin` (fraction of h0).
    pub fn with_margin(mut self, margin: f64) -> Chooser {
        self.margin = margin;
        self
    }

    /// The surrogate's excursion margin (fraction of h0; infinite until calibrated).
    pub fn margin(&self) -> f64 {
        self.margin
    }

    /// The method name.
    pub fn name(&self) -> &'static str {
        self.kind.name()
    }

    /// The chooser's kind.
    pub fn kind(&self) -> ChooserKind {
        self.kind
    }

    /// The setting (index into the gain box) for each query.
    pub fn choose(&self, queries: &[Query]) -> Vec<usize> {
        match (self.kind, &self.net, &self.input, &self.output) {
            (ChooserKind::Table, ..) => {
                let Some(t) = &self.database else {
                    return vec![0; queries.len()];
                };
                let groups = t.groups();
                queries
                    .iter()
                    .map(|q| {
                        let ln_ri = q.features.roughness_index.max(1e-9).ln();
                        let nearest = (0..t.cases.len()).min_by(|&a, &b| {
                            let d = |c: usize| {
                                let dv = (q.speed_kmh - t.cases[c].speed_kmh) / 50.0;
                                let dr =
                                    (ln_ri - t.features[c].roughness_index.max(1e-9).ln()) / 0.25;
                                dv * dv + dr * dr
                            };
                            d(a).total_cmp(&d(b))
                        });
                        nearest.map_or(0, |c| {
                            let cases = &groups[&group_key(&t.cases[c])];
                            target(t, cases, q.a_rst)
                        })
                    })
                    .collect()
            }
            (ChooserKind::Surrogate, ..) => {
                let n = self.gain_box.len();
                let limit = GAP_BAND.half_width() - self.margin;
                let pred = self.forward(queries).unwrap_or_default();
                queries
                    .iter()
                    .enumerate()
                    .map(|(i, q)| match pred.get(i * n..(i + 1) * n) {
                        Some(p) => surrogate_choice(p, q.a_rst, limit, self.v_nominal),
                        None => 0,
                    })
                    .collect()
            }
            (_, Some(net), Some(input), Some(output)) => {
                let rows: Vec<Vec<f64>> = queries.iter().map(|q| q.inputs().to_vec()).collect();
                predict(net, input, output, &rows)
                    .iter()
                    .map(|p| project(&self.gain_box, p))
                    .collect()
            }
            _ => vec![0; queries.len()],
        }
    }

    /// Save the chooser's configuration, normalisers and weights into `dir` (`config.json`,
    /// `model.bpk`; the table chooser saves its configuration only).
    pub fn save(&self, dir: &std::path::Path) -> Result<(), NnError> {
        #[derive(Serialize)]
        struct Saved<'a> {
            kind: ChooserKind,
            inputs: &'static str,
            gain_box: &'a [Setting],
            input: &'a Option<Normaliser>,
            output: &'a Option<Normaliser>,
            final_loss: f64,
            excursion_margin: Option<f64>,
        }
        let saved = Saved {
            kind: self.kind,
            inputs: "speed_kmh, ln a_g_max, ln roughness_index, a_rst",
            gain_box: &self.gain_box,
            input: &self.input,
            output: &self.output,
            final_loss: self.final_loss,
            excursion_margin: (self.kind == ChooserKind::Surrogate).then_some(self.margin),
        };
        crate::results::write_json(&dir.join("config.json"), &saved)?;
        let path = dir.join("model.bpk");
        let record = match &self.net {
            Some(Net::Bpn(b)) => (**b).clone().save_file(&path),
            Some(Net::Mlp(m)) => m.clone().save_file(&path),
            None => return Ok(()),
        };
        record.map_err(|e| NnError::Record {
            path,
            message: e.to_string(),
        })
    }
}

/// The target rule on the surrogate's predictions `pred` (per setting: ln a_v, excursion,
/// ln(v_rms + 0.1)) at `a_rst`, robust meaning a predicted excursion within `limit`, the cost
/// a_v / a_rst + v_rms / `v_nominal`.
fn surrogate_choice(pred: &[Vec<f64>], a_rst: f64, limit: f64, v_nominal: f64) -> usize {
    let robust: Vec<usize> = (0..pred.len()).filter(|&s| pred[s][1] <= limit).collect();
    let cost = |s: usize| pred[s][0].exp() / a_rst + (pred[s][2].exp() - 0.1) / v_nominal;
    let by = |set: &[usize], k: usize| {
        set.iter()
            .copied()
            .min_by(|&a, &b| pred[a][k].total_cmp(&pred[b][k]))
    };
    let meeting: Vec<usize> = robust
        .iter()
        .copied()
        .filter(|&s| pred[s][0] <= a_rst.ln())
        .collect();
    meeting
        .iter()
        .copied()
        .min_by(|&a, &b| cost(a).total_cmp(&cost(b)))
        .or_else(|| by(&robust, 0))
        .or_else(|| by(&(0..pred.len()).collect::<Vec<_>>(), 1))
        .unwrap_or(0)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::studies::graded::gain_box;

    #[test]
    fn projection_returns_each_setting_for_its_own_coordinates() {
        let b = gain_box();
        for (i, s) in b.iter().enumerate() {
            assert_eq!(project(&b, &s.coordinates()), i, "{}", s.label());
        }
        let mut p = b[41].coordinates();
        p[0] = 0.4;
        assert_eq!(b[project(&b, &p)].law, maglev_env::ControlLaw::Ems);
    }

    #[test]
    fn the_surrogate_rule_prefers_predicted_robust_settings() {
        let pred = vec![
            vec![0.05f64.ln(), 0.2, 3.0],
            vec![0.04f64.ln(), 0.3, 1.0],
            vec![0.01f64.ln(), 0.7, 0.5],
        ];
        let choose = |a| surrogate_choice(&pred, a, 0.55, 20.0);
        assert_eq!(choose(0.1), 1, "meets at the least cost");
        assert_eq!(choose(0.045), 1);
        assert_eq!(choose(0.02), 1, "none meets: lowest a_v of the robust");
        assert_eq!(
            surrogate_choice(&pred, 0.02, 0.1, 20.0),
            0,
            "none robust: least excursion"
        );
    }
}
