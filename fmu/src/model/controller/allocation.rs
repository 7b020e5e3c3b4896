//! From the wheel speeds the control law wants to the cylinder speeds that produce them.
//!
//! Each leg's wheel centre moves on a circle about C (MODEL.md §2.3), driven by two cylinders in
//! series: the coupled Jacobian has rank 1 (§3.4), so one cylinder at a time suffices, and the
//! other stays where it is. Which one follows the order of MODEL.md §7.4 c, extended to the whole
//! workspace: extending (wheel down, frame up) first brings a dropping cylinder that is below
//! neutral back to neutral, then the lifting cylinder up to its (neutral) top, then the dropping
//! cylinder beyond neutral; retracting runs the same path backwards. Along that path the leg
//! angle rises monotonically, so any wheel height in reach has exactly one pose.
//!
//! Limits, in this order:
//! 1. the fastest cylinder of the four is held to `max_cylinder_speed` by scaling all four legs
//!    by the same factor (the ratio between the legs, i.e. the commanded heave/pitch/roll
//!    direction, is kept);
//! 2. no cylinder is commanded past the next switch point within one step: it lands on it, 0.1 µm
//!    short (the chassis integrates a held velocity exactly);
//! 3. toward a stroke end (a hard stop of the chassis) the limit is conservative, because the
//!    command is applied over an interval the controller does not know in advance and, under a
//!    parallel (Jacobi) master, from a sample one interval old, while the chassis still moves
//!    with the command it holds ([`InFlight`]): the travel of that command over the last interval
//!    is taken off the remaining stroke first, and the rest is covered over
//!    [`STROKE_APPROACH`] intervals (slowing down before the stop). Under a Gauss–Seidel master
//!    (fresh sample) this only makes the rod creep the last millimetres in; under a Jacobi one
//!    with constant steps it lands on the stroke end without pushing it (issue 12).

use serde::{Deserialize, Serialize};

use super::parameters::LevelingParameters;
use crate::model::chassis::{Cylinders, LEG_COUNT};

/// Lengths closer than this to a switch point count as on it (m).
const ON_POINT: f64 = 1e-6;
/// A rod lands this far short of a switch point or stroke end (m): on it for the allocation,
/// but not pushing into the chassis' hard stop (which would report a stop event every time a
/// leg returns to neutral).
const LANDING_MARGIN: f64 = 1e-7;
/// Toward a stroke end, the remaining stroke (after the in-flight travel) is covered over this
/// many intervals at most: a margin of 25 % for a next interval longer than the last one.
pub const STROKE_APPROACH: f64 = 1.25;

/// The cylinder speeds the chassis may still be applying before the new command takes effect,
/// and for how long: the controller's previous commands over the last interval seen. Under a
/// Gauss–Seidel master they are already in the sample (the reserve is then only a margin); under
/// a Jacobi master they move the rods on while the new command waits for the next exchange.
/// The reserve is exact only while the communication step is constant: a next interval more
/// than [`STROKE_APPROACH`] times the last one can still carry a rod onto its stop, where the
/// chassis holds it and logs a notice (docs/controller.md).
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct InFlight {
    pub velocities: [Cylinders; LEG_COUNT],
    /// Length of the interval they are held over (s).
    pub interval: f64,
}

/// Which cylinder moves a leg.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum ActiveCylinder {
    Lift,
    Drop,
}

/// One leg's plan for the next step.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
struct LegPlan {
    cylinder: ActiveCylinder,
    /// Unlimited rod speed for the requested wheel speed (m/s).
    rate: f64,
    /// The length the rod may reach at most within the step (switch point or stroke end).
    limit: f64,
    /// Whether `limit` is a stroke end (a hard stop) rather than the neutral switch point.
    stroke_end: bool,
}

/// The cylinder speeds for all legs, and how much the request was scaled down.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct Allocation {
    pub rates: [Cylinders; LEG_COUNT],
    /// Factor (≤ 1) applied to every leg's request to respect the speed limit.
    pub scale: f64,
}

/// Vertical wheel-centre travel per metre of each cylinder (+Y of the leg frame, i.e. down) at
/// `lengths`: (∂Y/∂L1, ∂Y/∂L2), both positive over the stroke box (MODEL.md §2.3).
pub fn wheel_travel_per_stroke(parameters: &LevelingParameters, lengths: &Cylinders) -> (f64, f64) {
    let geometry = &parameters.leg_geometry;
    let pose = geometry.pose(lengths.lift, lengths.drop);
    let jacobian = geometry.jacobian(&pose, lengths.lift, lengths.drop);
    (jacobian.wheel_per_lift.y, jacobian.wheel_per_drop.y)
}

/// The wheel-centre height of the leg relative to its neutral pose (m, + = wheel further down
/// in the leg frame, i.e. the frame higher above that wheel).
pub fn wheel_drop(parameters: &LevelingParameters, lengths: &Cylinders) -> f64 {
    let geometry = &parameters.leg_geometry;
    let neutral = geometry.pose(
        parameters.neutral_lift_length,
        parameters.neutral_drop_length,
    );
    geometry.pose(lengths.lift, lengths.drop).wheel.y - neutral.wheel.y
}

fn plan(parameters: &LevelingParameters, lengths: &Cylinders, wheel_rate: f64) -> LegPlan {
    let lift = parameters.lift_stroke();
    let drop = parameters.drop_stroke();
    let neutral_drop = parameters.neutral_drop_length;
    let (per_lift, per_drop) = wheel_travel_per_stroke(parameters, lengths);
    let (cylinder, limit, stroke_end) = if wheel_rate > 0.0 {
        if lengths.drop < neutral_drop - ON_POINT {
            (ActiveCylinder::Drop, neutral_drop, false)
        } else if lengths.lift < lift.max - ON_POINT {
            (ActiveCylinder::Lift, lift.max, true)
        } else {
            (ActiveCylinder::Drop, drop.max, true)
        }
    } else if lengths.drop > neutral_drop + ON_POINT {
        (ActiveCylinder::Drop, neutral_drop, false)
    } else if lengths.lift > lift.min + ON_POINT {
        (ActiveCylinder::Lift, lift.min, true)
    } else {
        (ActiveCylinder::Drop, drop.min, true)
    };
    let per_stroke = match cylinder {
        ActiveCylinder::Lift => per_lift,
        ActiveCylinder::Drop => per_drop,
    };
    let rate = if per_stroke > 0.0 {
        wheel_rate / per_stroke
    } else {
        0.0
    };
    LegPlan {
        cylinder,
        rate,
        limit,
        stroke_end,
    }
}

/// The cylinder speeds (m/s) that move each leg's wheel at `wheel_rates` (m/s, + = down) over the
/// next `step` seconds, within the speed limit and the strokes, while the chassis may still be
/// applying `in_flight` before them.
pub fn allocate(
    parameters: &LevelingParameters,
    lengths: &[Cylinders; LEG_COUNT],
    wheel_rates: &[f64; LEG_COUNT],
    step: f64,
    in_flight: &InFlight,
) -> Allocation {
    let plans: [LegPlan; LEG_COUNT] =
        std::array::from_fn(|leg| match (lengths.get(leg), wheel_rates.get(leg)) {
            (Some(lengths), Some(&rate)) if rate.is_finite() && rate != 0.0 => {
                plan(parameters, lengths, rate)
            }
            _ => LegPlan {
                cylinder: ActiveCylinder::Lift,
                rate: 0.0,
                limit: 0.0,
                stroke_end: false,
            },
        });
    let fastest = plans.iter().fold(0.0_f64, |m, p| m.max(p.rate.abs()));
    let scale = if fastest > parameters.max_cylinder_speed {
        parameters.max_cylinder_speed / fastest
    } else {
        1.0
    };
    let rates = std::array::from_fn(|leg| {
        let (Some(plan), Some(lengths)) = (plans.get(leg), lengths.get(leg)) else {
            return Cylinders::default();
        };
        if plan.rate == 0.0 {
            return Cylinders::default();
        }
        let held = in_flight.velocities.get(leg).copied().unwrap_or_default();
        let (current, held) = match plan.cylinder {
            ActiveCylinder::Lift => (lengths.lift, held.lift),
            ActiveCylinder::Drop => (lengths.drop, held.drop),
        };
        // Land exactly on the limit rather than pass it (and never move away from a limit
        // the rod is already beyond).
        let wanted = plan.rate * scale;
        let landing = plan.limit - LANDING_MARGIN * wanted.signum();
        let remaining = (landing - current) * wanted.signum();
        let room = if plan.stroke_end {
            // What the held command still moves the rod toward the stop (nothing if it moves
            // away), then the rest over more than one interval.
            let coming = (held * wanted.signum()).max(0.0) * in_flight.interval.max(0.0);
            (remaining - coming) / (STROKE_APPROACH * step)
        } else {
            remaining / step
        };
        // (`clamp` needs a room that is a number: 0/0 from a zero step counts as none.)
        let rate = if remaining <= 0.0 || room.is_nan() || room <= 0.0 {
            0.0
        } else {
            wanted.clamp(-room, room)
        };
        match plan.cylinder {
            ActiveCylinder::Lift => Cylinders {
                lift: rate,
                drop: 0.0,
            },
            ActiveCylinder::Drop => Cylinders {
                lift: 0.0,
                drop: rate,
            },
        }
    });
    Allocation { rates, scale }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn neutral() -> Cylinders {
        Cylinders {
            lift: 0.25,
            drop: 0.38,
        }
    }

    fn all(lengths: Cylinders) -> [Cylinders; LEG_COUNT] {
        [lengths; LEG_COUNT]
    }

    const H: f64 = 0.0075;
    const NONE: InFlight = InFlight {
        velocities: [Cylinders {
            lift: 0.0,
            drop: 0.0,
        }; LEG_COUNT],
        interval: 0.0,
    };

    #[test]
    fn extending_from_neutral_uses_the_dropping_cylinder_and_retracting_the_lifting_one() {
        let p = LevelingParameters::default();
        let a = allocate(&p, &all(neutral()), &[0.05, -0.05, 0.0, 0.02], H, &NONE);
        assert!(a.rates[0].drop > 0.0 && a.rates[0].lift == 0.0);
        assert!(a.rates[1].lift < 0.0 && a.rates[1].drop == 0.0);
        assert_eq!(a.rates[2], Cylinders::default());
        assert!(a.rates[3].drop > 0.0);
        assert_eq!(a.scale, 1.0);
    }

    #[test]
    fn the_rate_produces_the_requested_wheel_speed() {
        // Check against a finite difference of the forward kinematics, not the Jacobian.
        let p = LevelingParameters::default();
        let start = Cylinders {
            lift: 0.21,
            drop: 0.38,
        };
        for wheel_rate in [0.04, -0.04] {
            let a = allocate(&p, &all(start), &[wheel_rate; 4], H, &NONE);
            let rates = a.rates[0];
            let dt = 1e-4;
            let moved = Cylinders {
                lift: start.lift + rates.lift * dt,
                drop: start.drop + rates.drop * dt,
            };
            let achieved = (wheel_drop(&p, &moved) - wheel_drop(&p, &start)) / dt;
            assert!(
                (achieved - wheel_rate).abs() < 1e-5,
                "{achieved} {wheel_rate}"
            );
            // Below neutral the lifting cylinder does both directions.
            assert!(rates.drop == 0.0 && rates.lift != 0.0);
        }
    }

    #[test]
    fn the_fastest_cylinder_is_held_to_the_limit_and_the_others_scale_with_it() {
        let p = LevelingParameters::default();
        let requests = [1.0, 0.5, -0.25, 0.0];
        let a = allocate(&p, &all(neutral()), &requests, H, &NONE);
        let speeds: Vec<f64> = a
            .rates
            .iter()
            .map(|r| r.lift.abs().max(r.drop.abs()))
            .collect();
        let fastest = speeds.iter().cloned().fold(0.0, f64::max);
        assert!((fastest - p.max_cylinder_speed).abs() < 1e-12);
        assert!(a.scale < 1.0);
        // Legs 1 and 2 move the same cylinder at the same pose: the ratio of the requests stays.
        assert!((a.rates[1].drop / a.rates[0].drop - 0.5).abs() < 1e-12);
        assert_eq!(a.rates[3], Cylinders::default());
    }

    #[test]
    fn a_cylinder_lands_exactly_on_the_neutral_switch_point() {
        let p = LevelingParameters::default();
        let near = Cylinders {
            lift: 0.25,
            drop: 0.3805,
        };
        let a = allocate(&p, &all(near), &[-0.3; 4], H, &NONE);
        let landed = near.drop + a.rates[0].drop * H;
        assert!((landed - 0.38 - LANDING_MARGIN).abs() < 1e-15, "{landed}");
        assert_eq!(a.rates[0].lift, 0.0);
        // On the switch point the lifting cylinder takes over.
        let on = Cylinders {
            lift: 0.25,
            drop: 0.38,
        };
        let next = allocate(&p, &all(on), &[-0.3; 4], H, &NONE);
        assert!(next.rates[0].lift < 0.0 && next.rates[0].drop == 0.0);
    }

    #[test]
    fn strokes_are_never_exceeded() {
        let p = LevelingParameters::default();
        let top = Cylinders {
            lift: 0.25,
            drop: 0.48,
        };
        let bottom = Cylinders {
            lift: 0.15,
            drop: 0.32,
        };
        assert_eq!(
            allocate(&p, &all(top), &[0.5; 4], H, &NONE).rates,
            all(Cylinders::default())
        );
        assert_eq!(
            allocate(&p, &all(bottom), &[-0.5; 4], H, &NONE).rates,
            all(Cylinders::default())
        );
        // At the lifting cylinder's bottom, retracting continues with the dropping cylinder
        // below neutral, and extending from there brings the dropping cylinder back first.
        let low = Cylinders {
            lift: 0.15,
            drop: 0.38,
        };
        let down = allocate(&p, &all(low), &[-0.1; 4], H, &NONE);
        assert!(down.rates[0].drop < 0.0 && down.rates[0].lift == 0.0);
        let below = Cylinders {
            lift: 0.15,
            drop: 0.35,
        };
        let up = allocate(&p, &all(below), &[0.1; 4], H, &NONE);
        assert!(up.rates[0].drop > 0.0 && up.rates[0].lift == 0.0);
        // Near a stroke end the command slows down: it covers the rest over STROKE_APPROACH
        // steps, and lands on it once that is less than the speed limit's travel.
        let almost = Cylinders {
            lift: 0.25,
            drop: 0.4795,
        };
        let last = allocate(&p, &all(almost), &[0.5; 4], H, &NONE);
        let moved = last.rates[0].drop * H;
        let rest = 0.48 - LANDING_MARGIN - almost.drop;
        assert!((moved - rest / STROKE_APPROACH).abs() < 1e-15, "{moved}");
    }

    #[test]
    fn toward_a_stroke_end_the_held_command_is_reserved_and_a_delayed_master_never_pushes() {
        let p = LevelingParameters::default();
        // 1 mm below the top of the dropping cylinder, the chassis still holding 0.1 m/s
        // (0.75 mm per step): only the remaining 0.25 mm is commanded, over 1.25 steps.
        let near = Cylinders {
            lift: 0.25,
            drop: 0.479,
        };
        let held = InFlight {
            velocities: all(Cylinders {
                lift: 0.0,
                drop: 0.1,
            }),
            interval: H,
        };
        let a = allocate(&p, &all(near), &[0.5; 4], H, &held);
        let expected = (0.48 - LANDING_MARGIN - 0.479 - 0.1 * H) / (STROKE_APPROACH * H);
        assert!(
            (a.rates[0].drop - expected).abs() < 1e-12,
            "{:?}",
            a.rates[0]
        );
        // A held command moving away from the stop reserves nothing.
        let away = InFlight {
            velocities: all(Cylinders {
                lift: 0.0,
                drop: -0.1,
            }),
            interval: H,
        };
        let free = allocate(&p, &all(near), &[0.5; 4], H, &away);
        assert!(free.rates[0].drop > a.rates[0].drop);
        // Switch points (neutral) are still landed on exactly, without a reserve.
        let above = Cylinders {
            lift: 0.25,
            drop: 0.3805,
        };
        let down = InFlight {
            velocities: all(Cylinders {
                lift: 0.0,
                drop: -0.2,
            }),
            interval: H,
        };
        let landing = allocate(&p, &all(above), &[-0.3; 4], H, &down);
        let landed = above.drop + landing.rates[0].drop * H;
        assert!((landed - 0.38 - LANDING_MARGIN).abs() < 1e-15, "{landed}");
        // The Jacobi order: the command computed from the lengths at t_k (with the command the
        // chassis holds over [t_k, t_k+1] in flight) is applied over [t_k+1, t_k+2]. Full speed
        // toward the top of the dropping cylinder from 20 mm below: the rod reaches it (within
        // 1 µm) and is never pushed, in either order.
        for delayed in [false, true] {
            let mut length = 0.46;
            let mut applied = Cylinders::default();
            let mut arrived = None;
            for k in 0..200 {
                let lengths = all(Cylinders {
                    lift: 0.25,
                    drop: length,
                });
                let in_flight = InFlight {
                    velocities: all(applied),
                    interval: H,
                };
                let command = allocate(&p, &lengths, &[1.0; 4], H, &in_flight).rates[0];
                if !delayed {
                    applied = command;
                }
                assert!(
                    length + applied.drop * H <= 0.48,
                    "delayed {delayed}: pushed at step {k} from {length}"
                );
                length += applied.drop * H;
                applied = command;
                if arrived.is_none() && length > 0.48 - 1e-6 {
                    arrived = Some(k);
                }
            }
            // 20 mm at 1.5 mm per step take 14 steps; the approach adds a few.
            let arrived = arrived.unwrap_or(usize::MAX);
            assert!(
                arrived < 40,
                "delayed {delayed}: arrived after {arrived} steps"
            );
        }
    }

    #[test]
    fn wheel_travel_per_stroke_is_about_two_near_neutral() {
        // MODEL.md §2.3: 1.7–2.4 mm of wheel travel per mm of stroke.
        let p = LevelingParameters::default();
        let (per_lift, per_drop) = wheel_travel_per_stroke(&p, &neutral());
        assert!((1.7..2.4).contains(&per_lift), "{per_lift}");
        assert!((1.7..2.4).contains(&per_drop), "{per_drop}");
    }
}
