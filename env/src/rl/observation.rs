//! The observation: 6 train channels (the last two the episode's a_rst and the roughness index
//! the train has sensed so far), then 7 channels per
//! vehicle (the last three the measured states of the `ems`/`lqr` laws: the car-body and magnet
//! absolute velocities y2', y1' and the suspension stroke y2 - y1), each scaled to order one
//! and clipped to its bounds (non-finite values, only possible at the failing step of a lost
//! levitation, are written as 0).

use crate::simulation::Simulation;

/// One kind of observation channel: its name and its bounds.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Channel {
    /// Name; a vehicle channel is suffixed `_k` with k = 1..N.
    pub name: &'static str,
    /// Lower bound.
    pub low: f32,
    /// Upper bound.
    pub high: f32,
}

impl Channel {
    const fn new(name: &'static str, low: f32, high: f32) -> Channel {
        Channel { name, low, high }
    }

    /// `x` as f32 clipped to the bounds, 0 for NaN.
    #[inline]
    pub fn clip(&self, x: f64) -> f32 {
        let x = x as f32;
        if x.is_nan() {
            0.0
        } else {
            x.clamp(self.low, self.high)
        }
    }
}

/// Speed scale of the observation (km/h): channel 0 is v / 600 km/h.
pub const SPEED_SCALE_KMH: f64 = 600.0;
/// Scale of the mid-span guideway acceleration (m/s^2): channel 3 is a / (1 m/s^2).
pub const A_G_SCALE: f64 = 1.0;
/// Scale of the prescribed car-body acceleration (m/s^2): channel 4 is a_rst / 0.2 m/s^2.
pub const A_RST_SCALE: f64 = 0.2;
/// Scale of the roughness index (m/s^2): channel 5 is ln(1 + roughness_index / 0.1 m/s^2).
pub const ROUGHNESS_SCALE: f64 = 0.1;
/// Scale of the car-body and magnet absolute velocities y2', y1' (m/s): y' / (0.01 m/s).
pub const VELOCITY_SCALE: f64 = 0.01;
/// Scale of the suspension stroke y2 - y1 (m): (y2 - y1) / (1 mm).
pub const STROKE_SCALE: f64 = 1.0e-3;
/// Number of train channels (before the vehicle channels).
pub const TRAIN_LEN: usize = TRAIN_CHANNELS.len();
/// Number of channels of each vehicle.
pub const VEHICLE_LEN: usize = VEHICLE_CHANNELS.len();

/// Train speed v / 600 km/h.
pub const SPEED: Channel = Channel::new("speed", 0.0, 4.0);
/// Lead vehicle position x_1 / (v t_end).
pub const POSITION: Channel = Channel::new("position", 0.0, 1.0);
/// Mid-span deflection u_d(L/2) / u_ref, u_ref = p0 L^3 / (48 EI), positive downward.
pub const DEFLECTION: Channel = Channel::new("mid_span_deflection", -20.0, 20.0);
/// Mid-span guideway acceleration / (1 m/s^2).
pub const GUIDEWAY_ACCELERATION: Channel = Channel::new("mid_span_acceleration", -20.0, 20.0);
/// The episode's prescribed car-body acceleration a_rst / 0.2 m/s^2: bounds [0, 10], i.e.
/// a_rst up to 2 m/s^2, the upper end of [`super::draws::A_RST_BOUNDS`] (never clipped).
pub const A_RST: Channel = Channel::new("a_rst", 0.0, 10.0);
/// The roughness index as the train measures it, ln(1 + roughness_index / 0.1 m/s^2): the RMS
/// over the vehicles and the steps so far (or the last `control.roughness_window` metres) of
/// the second time difference of the sensed rail position ([`Simulation::roughness_index`],
/// `docs/model.md` 5.10), which grades the track (about 0.3 m/s^2 on a smooth span at
/// 350 km/h, 6.7 on the printed Av; the bound 10 is 2.2e3 m/s^2).
pub const ROUGHNESS: Channel = Channel::new("roughness_index", 0.0, 10.0);
/// Gap deviation (h_k - h0) / h0 (0 without a gap).
pub const GAP: Channel = Channel::new("gap_deviation", -1.0, 1.0);
/// Car-body acceleration a_v / a_rst, positive downward.
pub const BODY_ACCELERATION: Channel = Channel::new("car_body_acceleration", -20.0, 20.0);
/// Flux error e_k / gamma0, e = gamma0 - i/h (0 without a coil).
pub const FLUX: Channel = Channel::new("flux_error", -2.0, 2.0);
/// Vehicle k on the span: 0 or 1.
pub const ON_SPAN: Channel = Channel::new("on_span", 0.0, 1.0);
/// Car-body absolute velocity y2' / (0.01 m/s), positive downward (an integrated accelerometer).
pub const BODY_VELOCITY: Channel = Channel::new("car_body_velocity", -20.0, 20.0);
/// Suspension stroke (y2 - y1) / (1 mm), positive when the car body is below its static position
/// relative to the magnet.
pub const STROKE: Channel = Channel::new("suspension_stroke", -20.0, 20.0);
/// Magnet absolute velocity y1' / (0.01 m/s), positive downward.
pub const MAGNET_VELOCITY: Channel = Channel::new("magnet_velocity", -20.0, 20.0);

/// The train channels, in order.
pub const TRAIN_CHANNELS: [Channel; 6] = [
    SPEED,
    POSITION,
    DEFLECTION,
    GUIDEWAY_ACCELERATION,
    A_RST,
    ROUGHNESS,
];
/// The channels of each vehicle, in order.
pub const VEHICLE_CHANNELS: [Channel; 7] = [
    GAP,
    BODY_ACCELERATION,
    FLUX,
    ON_SPAN,
    BODY_VELOCITY,
    STROKE,
    MAGNET_VELOCITY,
];

/// Names and bounds of the observation of a train of `count` vehicles.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct ObservationSpec {
    /// Channel names (`gap_deviation_1`, ...).
    pub names: Vec<String>,
    /// Lower bounds.
    pub low: Vec<f32>,
    /// Upper bounds.
    pub high: Vec<f32>,
}

impl ObservationSpec {
    /// The spec for N = `count` vehicles: 6 + 7 N channels.
    pub fn new(count: usize) -> ObservationSpec {
        let vehicles = (1..=count).flat_map(|k| VEHICLE_CHANNELS.iter().map(move |c| (c, Some(k))));
        let channels: Vec<_> = TRAIN_CHANNELS
            .iter()
            .map(|c| (c, None))
            .chain(vehicles)
            .collect();
        ObservationSpec {
            names: channels
                .iter()
                .map(|(c, k)| match k {
                    Some(k) => format!("{}_{k}", c.name),
                    None => c.name.to_string(),
                })
                .collect(),
            low: channels.iter().map(|(c, _)| c.low).collect(),
            high: channels.iter().map(|(c, _)| c.high).collect(),
        }
    }

    /// Number of channels 6 + 7 N.
    pub fn len(&self) -> usize {
        self.names.len()
    }

    /// Never true: the train channels are always there.
    pub fn is_empty(&self) -> bool {
        self.names.is_empty()
    }
}

/// The scales that turn the simulation's state into the observation.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ObservationScales {
    /// Reference deflection u_ref = p0 L^3 / (48 EI) (m).
    pub u_ref: f64,
    /// Whether the vehicles have a gap and a coil (the maglev model).
    pub maglev: bool,
}

/// Write the observation of `sim` in an episode with prescribed car-body acceleration `a_rst`
/// (m/s^2) into `out` (length 6 + 7 N).
pub fn write_observation(
    sim: &Simulation,
    scales: &ObservationScales,
    a_rst: f64,
    out: &mut [f32],
) {
    let m = sim.model();
    out[0] = SPEED.clip(m.params.train.speed_kmh / SPEED_SCALE_KMH);
    out[1] = POSITION.clip(sim.lead_position() / (m.speed * m.params.t_end()));
    out[2] = DEFLECTION.clip(sim.mid_span_deflection() / scales.u_ref);
    out[3] = GUIDEWAY_ACCELERATION.clip(sim.mid_span_acceleration() / A_G_SCALE);
    out[4] = A_RST.clip(a_rst / A_RST_SCALE);
    out[5] = ROUGHNESS.clip((sim.roughness_index() / ROUGHNESS_SCALE).ln_1p());
    let (h0, gamma0) = (m.vehicle.h0, m.vehicle.gamma0);
    for (k, o) in out[TRAIN_LEN..]
        .chunks_exact_mut(VEHICLE_LEN)
        .take(m.count)
        .enumerate()
    {
        if scales.maglev {
            o[0] = GAP.clip((sim.gap(k) - h0) / h0);
            o[2] = FLUX.clip(sim.flux_error(k) / gamma0);
        } else {
            o[0] = 0.0;
            o[2] = 0.0;
        }
        o[1] = BODY_ACCELERATION.clip(sim.car_body_acceleration(k) / a_rst);
        o[3] = if sim.on_span(k) { 1.0 } else { 0.0 };
        o[4] = BODY_VELOCITY.clip(sim.car_body_velocity(k) / VELOCITY_SCALE);
        o[5] = STROKE.clip(sim.suspension_stroke(k) / STROKE_SCALE);
        o[6] = MAGNET_VELOCITY.clip(sim.magnet_velocity(k) / VELOCITY_SCALE);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn spec_layout() {
        let s = ObservationSpec::new(2);
        assert_eq!(s.len(), 20);
        assert_eq!(s.names[4], "a_rst");
        assert_eq!((s.low[4], s.high[4]), (0.0, 10.0));
        assert_eq!(s.names[5], "roughness_index");
        assert_eq!((s.low[5], s.high[5]), (0.0, 10.0));
        assert_eq!(s.names[6], "gap_deviation_1");
        assert_eq!(s.names[9], "on_span_1");
        assert_eq!(s.names[10], "car_body_velocity_1");
        assert_eq!(s.names[11], "suspension_stroke_1");
        assert_eq!(s.names[12], "magnet_velocity_1");
        assert_eq!(s.names[13], "gap_deviation_2");
        assert_eq!(s.names[19], "magnet_velocity_2");
        assert_eq!((s.low[10], s.high[10]), (-20.0, 20.0));
        assert_eq!((s.low[7], s.high[7]), (-20.0, 20.0));
        assert_eq!((s.low[8], s.high[8]), (-2.0, 2.0));
        // The largest a_rst accepted is at the channel's upper bound, not beyond.
        let top = super::super::draws::A_RST_BOUNDS.1 / A_RST_SCALE;
        assert_eq!(A_RST.clip(top), A_RST.high);
        assert_eq!(A_RST.high as f64, top);
    }

    #[test]
    fn clip_bounds_and_nan() {
        assert_eq!(GAP.clip(3.0), 1.0);
        assert_eq!(GAP.clip(-3.0), -1.0);
        assert_eq!(GAP.clip(f64::NAN), 0.0);
        assert_eq!(SPEED.clip(0.5), 0.5);
    }
}
