//! A whole-body vibration meter: a triaxial seat (Wd for x and y, Wk for z) and further points
//! measured along z (Wk), fed with accelerations at irregular instants (the ends of a time
//! integrator's sub-steps), between which the acceleration is taken as linear.
//!
//! The meter samples that piecewise-linear acceleration on a fixed grid t = k·Δ
//! ([`SAMPLE_INTERVAL`]) and advances every filter exactly for an input linear between two
//! grid samples (`filter`). Where a piece ends between two grid samples, the hold replaces the
//! kink by the chord over one interval Δ (2.5 ms); the default 7.5 ms sub-steps end on the grid.

use serde::{Deserialize, Serialize};

use super::filter::{Discretized, FilterState, SAMPLE_INTERVAL};
use super::measures::{running_decay, ChannelValues, Measures};
use super::weighting::Weighting;

/// How many vertical points besides the seat the meter measures.
pub const VERTICAL_POINTS: usize = 2;
/// ISO 2631-1 §7.2.3 (health): the seat's vector sum weights x and y by 1.4, z by 1.
pub const VECTOR_SUM_FACTORS: [f64; 3] = [1.4, 1.4, 1.0];
/// A piece longer than this (s) is no integrator sub-step (those are at most `solver.maxStep`
/// ≤ 0.1 s): it is not sampled, the grid restarts at its end. This bounds the cost of one call.
const LONGEST_PIECE: f64 = 1.0;

/// The accelerations at one instant (m/s², gravity excluded): the seat along its x, y, z axes
/// and the further points along their z axes.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct MeterInput {
    pub seat: [f64; 3],
    pub vertical: [f64; VERTICAL_POINTS],
}

const CHANNELS: usize = 3 + VERTICAL_POINTS;
const WEIGHTINGS: [Weighting; CHANNELS] = [
    Weighting::Wd,
    Weighting::Wd,
    Weighting::Wk,
    Weighting::Wk,
    Weighting::Wk,
];

impl MeterInput {
    fn channels(&self) -> [f64; CHANNELS] {
        let [x, y, z] = self.seat;
        let [a, b] = self.vertical;
        [x, y, z, a, b]
    }
}

/// Every value the meter shows.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct MeterValues {
    /// Seat x, y (Wd) and z (Wk).
    pub seat: [ChannelValues; 3],
    /// The seat's vector sum √((1.4·a_wx)² + (1.4·a_wy)² + a_wz²) of the overall r.m.s. values
    /// (ISO 2631-1 §7.2.3).
    pub seat_vector_sum: f64,
    /// The vertical points (Wk).
    pub vertical: [ChannelValues; VERTICAL_POINTS],
}

/// One weighted channel: its filter, its input at the last grid sample and its measures.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
struct Channel {
    filter: FilterState,
    sampled_input: f64,
    measures: Measures,
}

/// The meter's state: part of the simulated state (it is saved and restored with it).
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct VibrationMeter {
    /// Whether the first input has been given (before it, the meter is blank).
    started: bool,
    /// Grid samples taken since the start.
    samples: u64,
    /// Index k of the next grid sample, at k·Δ.
    next_sample: u64,
    /// The last input and its time: where the next linear piece starts.
    last_time: f64,
    last_input: MeterInput,
    channels: [Channel; CHANNELS],
}

impl VibrationMeter {
    /// A blank meter: the first [`VibrationMeter::restart`] or [`VibrationMeter::accept`]
    /// starts it.
    pub fn new() -> Self {
        Self::default()
    }

    /// Begins a new linear piece at (`time`, `input`). The first call starts the meter with
    /// every filter at rest under the constant `input` (a vehicle in static equilibrium before
    /// the start: no vibration); later calls move the piece's start there, so an acceleration
    /// that jumps at `time` (an input changed between two steps) is taken as it is.
    pub fn restart(&mut self, time: f64, input: &MeterInput) {
        if !self.started {
            self.start(time, input);
            return;
        }
        self.last_time = time;
        self.last_input = *input;
    }

    fn start(&mut self, time: f64, input: &MeterInput) {
        for ((channel, weighting), value) in self
            .channels
            .iter_mut()
            .zip(WEIGHTINGS)
            .zip(input.channels())
        {
            *channel = Channel {
                filter: FilterState::at_rest(Discretized::at_sample_rate(weighting), value),
                sampled_input: value,
                measures: Measures::default(),
            };
        }
        self.started = true;
        self.samples = 0;
        self.next_sample = grid_index_after(time);
        self.last_time = time;
        self.last_input = *input;
    }

    /// Ends the current piece at (`time`, `input`) and samples it: every grid instant in
    /// (start, `time`] gets the linear interpolation, and every filter and measure advances.
    pub fn accept(&mut self, time: f64, input: &MeterInput) {
        if !self.started {
            self.start(time, input);
            return;
        }
        let (start_time, start) = (self.last_time, self.last_input.channels());
        let end = input.channels();
        self.last_time = time;
        self.last_input = *input;
        let length = time - start_time;
        if !(length > 0.0 && length <= LONGEST_PIECE) {
            // Not a sub-step (backwards, NaN or too long): nothing to sample; the next piece
            // samples from its own start on (below).
            return;
        }
        // The grid instants in (start, time] only: at most LONGEST_PIECE/Δ + 1 of them.
        let first = self.next_sample.max(grid_index_after(start_time));
        let Some(count) = grid_index_after(time).checked_sub(first) else {
            return;
        };
        // Only for times beyond 2⁵³·Δ (where k·Δ is no longer exact) can rounding exceed this.
        let count = count.min((LONGEST_PIECE / SAMPLE_INTERVAL) as u64 + 2);
        let inverse_length = 1.0 / length;
        let decay = running_decay();
        // Per channel: its coefficients, the piece's start value and its rise over the piece.
        let mut lines = [(Discretized::at_sample_rate(Weighting::Wk), 0.0, 0.0); CHANNELS];
        for (((line, weighting), a), b) in lines.iter_mut().zip(WEIGHTINGS).zip(start).zip(end) {
            *line = (Discretized::at_sample_rate(weighting), a, b - a);
        }
        // Sample by sample, all channels in each: the grid instant's fraction of the piece is
        // computed once for the five, and each channel's coefficients are read where they are
        // used (channel by channel, the compiler hoisted them and spilled the copies to the stack
        // in every piece, more instructions than the five channels' states cost to load).
        // The index as f64, counted in f64: exact (the same value as `index as f64`) below 2⁵³,
        // and without the u64 → f64 conversion in every sample.
        let mut grid_index = first as f64;
        for _ in 0..count {
            let instant = grid_index * SAMPLE_INTERVAL;
            grid_index += 1.0;
            let fraction = ((instant - start_time) * inverse_length).clamp(0.0, 1.0);
            for (channel, &(constants, a, rise)) in self.channels.iter_mut().zip(&lines) {
                let value = a + rise * fraction;
                let weighted = channel
                    .filter
                    .advance(constants, channel.sampled_input, value);
                channel.measures.add(weighted, decay);
                channel.sampled_input = value;
            }
        }
        self.samples = self.samples.saturating_add(count);
        self.next_sample = first.saturating_add(count);
    }

    /// Samples the current piece only up to `time`, on its way to (`end_time`, `end_input`):
    /// the input at `time` is the linear interpolation between the piece's start and that end.
    /// A later call toward the same end, or [`VibrationMeter::accept`] of it, continues the same
    /// line, so the grid samples do not depend on where the piece was cut (up to rounding). The
    /// chassis uses it for a sub-step that runs past the communication point: the meter stops at
    /// the point served, not at the sub-step's end.
    pub fn accept_toward(&mut self, time: f64, end_time: f64, end_input: &MeterInput) {
        if !self.started {
            self.start(time, end_input);
            return;
        }
        let span = end_time - self.last_time;
        let fraction = if span > 0.0 {
            ((time - self.last_time) / span).clamp(0.0, 1.0)
        } else {
            1.0
        };
        let mut input = self.last_input;
        let toward = input
            .seat
            .iter_mut()
            .zip(end_input.seat)
            .chain(input.vertical.iter_mut().zip(end_input.vertical));
        for (value, end) in toward {
            *value += (end - *value) * fraction;
        }
        self.accept(time, &input);
    }

    /// The values over the samples taken so far.
    pub fn values(&self) -> MeterValues {
        let duration = self.samples as f64 * SAMPLE_INTERVAL;
        let [x, y, z, a, b] = self.channels.map(|c| c.measures.values(duration));
        let [kx, ky, kz] = VECTOR_SUM_FACTORS;
        MeterValues {
            seat: [x, y, z],
            seat_vector_sum: ((kx * x.rms).powi(2) + (ky * y.rms).powi(2) + (kz * z.rms).powi(2))
                .sqrt(),
            vertical: [a, b],
        }
    }

    /// Time covered by the samples so far (s).
    pub fn duration(&self) -> f64 {
        self.samples as f64 * SAMPLE_INTERVAL
    }
}

/// The index of the last grid instant at or before `time`, a grid instant within 10⁻⁹·Δ after
/// `time` counting as at it (the rounding of k·Δ); 0 for negative or non-finite times (the cast
/// saturates).
fn last_grid_index(time: f64) -> u64 {
    if time.is_finite() && time >= 0.0 {
        (time / SAMPLE_INTERVAL + 1e-9).floor() as u64
    } else {
        0
    }
}

/// The index of the first grid instant after `time`.
fn grid_index_after(time: f64) -> u64 {
    last_grid_index(time).saturating_add(1)
}
