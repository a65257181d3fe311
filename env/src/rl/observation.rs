//! The observation: 4 train channels, then 4 channels per vehicle, each scaled to order one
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

/// Train speed v / 600 km/h.
pub const SPEED: Channel = Channel::new("speed", 0.0, 4.0);
/// Lead vehicle position x_1 / (v t_end).
pub const POSITION: Channel = Channel::new("position", 0.0, 1.0);
/// Mid-span deflection u_d(L/2) / u_ref, u_ref = p0 L^3 / (48 EI), positive downward.
pub const DEFLECTION: Channel = Channel::new("mid_span_deflection", -20.0, 20.0);
/// Mid-span guideway acceleration / (1 m/s^2).
pub const GUIDEWAY_ACCELERATION: Channel = Channel::new("mid_span_acceleration", -20.0, 20.0);
/// Gap deviation (h_k - h0) / h0 (0 without a gap).
pub const GAP: Channel = Channel::new("gap_deviation", -1.0, 1.0);
/// Car-body acceleration a_v / a_rst, positive downward.
pub const BODY_ACCELERATION: Channel = Channel::new("car_body_acceleration", -20.0, 20.0);
/// Flux error e_k / gamma0, e = gamma0 - i/h (0 without a coil).
pub const FLUX: Channel = Channel::new("flux_error", -2.0, 2.0);
/// Vehicle k on the span: 0 or 1.
pub const ON_SPAN: Channel = Channel::new("on_span", 0.0, 1.0);

/// The train channels, in order.
pub const TRAIN_CHANNELS: [Channel; 4] = [SPEED, POSITION, DEFLECTION, GUIDEWAY_ACCELERATION];
/// The channels of each vehicle, in order.
pub const VEHICLE_CHANNELS: [Channel; 4] = [GAP, BODY_ACCELERATION, FLUX, ON_SPAN];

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
    /// The spec for N = `count` vehicles: 4 + 4 N channels.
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

    /// Number of channels 4 + 4 N.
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
    /// Prescribed car-body acceleration a_rst (m/s^2).
    pub a_rst: f64,
    /// Whether the vehicles have a gap and a coil (the maglev model).
    pub maglev: bool,
}

/// Write the observation of `sim` into `out` (length 4 + 4 N).
pub fn write_observation(sim: &Simulation, scales: &ObservationScales, out: &mut [f32]) {
    let m = sim.model();
    out[0] = SPEED.clip(m.params.train.speed_kmh / SPEED_SCALE_KMH);
    out[1] = POSITION.clip(sim.lead_position() / (m.speed * m.params.t_end()));
    out[2] = DEFLECTION.clip(sim.mid_span_deflection() / scales.u_ref);
    out[3] = GUIDEWAY_ACCELERATION.clip(sim.mid_span_acceleration() / A_G_SCALE);
    let (h0, gamma0) = (m.vehicle.h0, m.vehicle.gamma0);
    for (k, o) in out[4..].chunks_exact_mut(4).take(m.count).enumerate() {
        if scales.maglev {
            o[0] = GAP.clip((sim.gap(k) - h0) / h0);
            o[2] = FLUX.clip(sim.flux_error(k) / gamma0);
        } else {
            o[0] = 0.0;
            o[2] = 0.0;
        }
        o[1] = BODY_ACCELERATION.clip(sim.car_body_acceleration(k) / scales.a_rst);
        o[3] = if sim.on_span(k) { 1.0 } else { 0.0 };
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn spec_layout() {
        let s = ObservationSpec::new(2);
        assert_eq!(s.len(), 12);
        assert_eq!(s.names[4], "gap_deviation_1");
        assert_eq!(s.names[11], "on_span_2");
        assert_eq!((s.low[5], s.high[5]), (-20.0, 20.0));
        assert_eq!((s.low[6], s.high[6]), (-2.0, 2.0));
    }

    #[test]
    fn clip_bounds_and_nan() {
        assert_eq!(GAP.clip(3.0), 1.0);
        assert_eq!(GAP.clip(-3.0), -1.0);
        assert_eq!(GAP.clip(f64::NAN), 0.0);
        assert_eq!(SPEED.clip(0.5), 0.5);
    }
}
