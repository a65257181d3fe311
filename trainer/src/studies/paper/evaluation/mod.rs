//! The evaluations: a method chooses PI gains for a case (speed, guideway condition, prescribed
//! acceleration a_rst), a closed-loop passage runs with them, and the achieved response is
//! scored. Every method is evaluated here, the learned ones and their yardsticks alike.
//!
//! - [`neuro_pi`]: the neuro-PI evaluation of Sections 5.3-5.4 (every method on every case)
//!   and the Fig. 13-14 check;
//! - [`baseline`]: the supervised database baseline (the learning database interpolated, no
//!   network);
//! - [`best_constant`]: the best constant PI pair of the RL action box, found by search;
//! - [`benchmark`]: the summary of an evaluation per condition, a_rst and method;
//! - [`lever`]: the lever of the PI gains against Ki at the resonant speed.

pub mod baseline;
pub mod benchmark;
pub mod best_constant;
pub mod lever;
pub mod neuro_pi;
