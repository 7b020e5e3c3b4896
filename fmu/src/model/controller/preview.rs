//! Feed-forward from what lies ahead of the legs, on top of the feedback.
//!
//! Two sources of the reference wheel drop ΔY_i(s) of leg i (+ = wheel down, frame up):
//!
//! * **terrain preview** (`preview.enabled`, the obstacle known in advance): MODEL.md §7.4 c,
//!   ΔY_i = e(x̂_F) − e(x̂_i), the front wheel's envelope height (the rear frame rises with the
//!   front axle) minus this wheel's own (the leg absorbs its own obstacle), the wheel positions x̂
//!   being those of the design pose translated by s, each leg following the front wheel on its
//!   side;
//! * **wheelbase preview** (`wheelbasePreview.enabled`, no terrain knowledge): the ground the
//!   front wheel on the leg's side measured when it was where this leg's wheel is about to be
//!   ([`super::trail`]), ΔY_i = −g(s − (L_f − x_i)); the rise of J with the front axle is left to
//!   the joint-pitch feedback.
//!
//! Legs are rate limited (top wheel speed v). Over the window of ±`horizon` around the next
//! sample (distances s + speed·τ), the feed-forward plans the v-limited motion closest to the
//! reference in the worst case: the midpoint of the lower and upper v-Lipschitz envelopes,
//! x* = ½·(min_τ (r(τ) + v·|τ|) + max_τ (r(τ) − v·|τ|)), whose largest error (U − L)/2 is the
//! smallest any v-limited motion can achieve. Where the reference is slow enough x* = r; where it
//! is not, the leg starts early and its motion is centred on the terrain's, at any speed. The
//! feed-forward is a servo on x* that remembers what it has delivered: what a saturated step
//! could not do is made up for later.

use serde::{Deserialize, Serialize};

use super::allocation::wheel_travel_per_stroke;
use super::law::Measurements;
use super::parameters::{LevelingParameters, PreviewSource};
use super::scan_map::{Profile, ScanMap};
use super::trail::{Trail, TrailGeometry, TrailSample};
use crate::model::chassis::LEG_COUNT;
use crate::model::terrain::Terrain;

/// Most samples on each side of the planning window (2 s at 7.5 ms).
const MAX_WINDOW: i64 = 267;

/// Where the reference comes from.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
enum Source {
    Terrain(Terrain),
    Trail(Trail),
    Scanner(Scanned),
}

/// The scanner preview: the mapped ground and each leg's reference at the first sample, which
/// is subtracted (the feedback's targets are latched there too), so that a constant grade or
/// cross slope, which the rigid vehicle already lies on, asks nothing of the legs.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
struct Scanned {
    map: ScanMap,
    start: Option<[f64; LEG_COUNT]>,
}

/// Track of leg `leg` in the scan map: 0 the left (legs 1, 3), 1 the right (legs 2, 4).
fn track(leg: usize) -> usize {
    leg % 2
}

/// The wheels whose envelopes the scanner preview's reference reads, per track.
#[derive(Debug, Clone, Copy)]
enum Wheel {
    Front,
    FrontLeg,
    RearLeg,
}

fn wheel_of_leg(leg: usize) -> Wheel {
    if leg < 2 {
        Wheel::FrontLeg
    } else {
        Wheel::RearLeg
    }
}

/// Where `wheel` is along the path relative to J in the design pose (m).
fn wheel_x(parameters: &LevelingParameters, wheel: Wheel) -> f64 {
    match wheel {
        Wheel::Front => parameters.layout.front_axle_x,
        Wheel::FrontLeg => parameters.layout.front_legs_x,
        Wheel::RearLeg => parameters.layout.rear_legs_x,
    }
}

/// The scanner preview's reference before the start is subtracted (see [`Preview::reference`]),
/// `envelope(track, wheel, u)` the wheel-centre envelope of that wheel on that track at u.
fn scanned_reference(
    parameters: &LevelingParameters,
    distance: f64,
    envelope: impl Fn(usize, Wheel, f64) -> f64,
) -> [f64; LEG_COUNT] {
    let front_u = distance + wheel_x(parameters, Wheel::Front);
    // One front-wheel envelope per track, shared by that side's two legs.
    let front: [f64; 2] = if parameters.preview.follow_front_axle {
        std::array::from_fn(|side| envelope(side, Wheel::Front, front_u))
    } else {
        [0.0; 2]
    };
    std::array::from_fn(|leg| {
        let wheel = wheel_of_leg(leg);
        let leg_z = envelope(track(leg), wheel, distance + wheel_x(parameters, wheel));
        front.get(track(leg)).copied().unwrap_or(0.0) - leg_z
    })
}

/// The reference read straight from the map.
fn mapped_reference(
    parameters: &LevelingParameters,
    map: &ScanMap,
    distance: f64,
) -> [f64; LEG_COUNT] {
    let radius = parameters.preview.tyre_radius;
    scanned_reference(parameters, distance, |track, _, u| {
        map.wheel_centre_envelope(track, u, radius)
    })
}

/// The mapped ground one request reads: per track (left, right) and wheel (front, front legs,
/// rear legs), the node points under that wheel over the whole planning window, copied once.
struct WindowGround<'a> {
    profiles: [[Profile<'a>; 3]; 2],
}

impl<'a> WindowGround<'a> {
    /// For J's distances within [`nearest`, `farthest`].
    fn new(parameters: &LevelingParameters, map: &'a ScanMap, nearest: f64, farthest: f64) -> Self {
        let radius = parameters.preview.tyre_radius;
        let profile = |track: usize, wheel: Wheel| {
            let x = wheel_x(parameters, wheel);
            Profile::new(map, track, nearest + x, farthest + x, radius)
        };
        Self {
            profiles: std::array::from_fn(|track| {
                [
                    profile(track, Wheel::Front),
                    profile(track, Wheel::FrontLeg),
                    profile(track, Wheel::RearLeg),
                ]
            }),
        }
    }

    /// [`mapped_reference`], to the bit.
    fn reference(&self, parameters: &LevelingParameters, distance: f64) -> [f64; LEG_COUNT] {
        let radius = parameters.preview.tyre_radius;
        scanned_reference(parameters, distance, |track, wheel, u| {
            self.profiles
                .get(track)
                .and_then(|wheels| wheels.get(wheel as usize))
                .map_or(0.0, |profile| profile.wheel_centre_envelope(u, radius))
        })
    }
}

/// The preview's model and the feed-forward displacement delivered so far per leg.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Preview {
    source: Source,
    /// Feed-forward wheel drop delivered so far (m).
    delivered: [f64; LEG_COUNT],
}

/// Lateral side of leg `leg` (legs 1, 3 left, 2, 4 right), in units of the half-track.
pub fn side(leg: usize) -> f64 {
    if leg.is_multiple_of(2) {
        1.0
    } else {
        -1.0
    }
}

/// Longitudinal position of leg `leg`'s wheel relative to J at the neutral pose (m).
pub fn leg_x(parameters: &LevelingParameters, leg: usize) -> f64 {
    if leg < 2 {
        parameters.layout.front_legs_x
    } else {
        parameters.layout.rear_legs_x
    }
}

impl Preview {
    /// The preview the parameters ask for (terrain preview first, from the scanner or the
    /// obstacle's parameters), or none.
    pub fn new(parameters: &LevelingParameters) -> Option<Self> {
        let source = if parameters.preview.enabled {
            match parameters.preview.source {
                PreviewSource::Obstacle => {
                    Source::Terrain(Terrain::new(&parameters.preview.obstacle))
                }
                PreviewSource::Scanner => Source::Scanner(Scanned {
                    map: ScanMap::new(
                        parameters.preview.scanner_range,
                        parameters.layout.front_axle_x,
                    ),
                    start: None,
                }),
            }
        } else if parameters.wheelbase_preview {
            let l = &parameters.layout;
            Source::Trail(Trail::new(TrailGeometry {
                front_axle_x: l.front_axle_x,
                front_axle_z: l.front_axle_z,
                half_track: l.half_track,
                rear_cg_x: l.rear_cg_x,
                rear_cg_z: l.rear_cg_z,
            }))
        } else {
            return None;
        };
        Some(Self {
            source,
            delivered: [0.0; LEG_COUNT],
        })
    }

    /// The reference wheel drop of every leg when J has travelled `distance` (m).
    pub fn reference(&self, parameters: &LevelingParameters, distance: f64) -> [f64; LEG_COUNT] {
        self.reference_on(parameters, distance, None)
    }

    /// [`Self::reference`], the scanner preview's read from `window` if given (the same values).
    fn reference_on(
        &self,
        parameters: &LevelingParameters,
        distance: f64,
        window: Option<&WindowGround>,
    ) -> [f64; LEG_COUNT] {
        let layout = &parameters.layout;
        match &self.source {
            Source::Terrain(terrain) => {
                let radius = parameters.preview.tyre_radius;
                let front_x = parameters.preview.front_axle_start_x + distance;
                let joint_x = front_x - layout.front_axle_x;
                std::array::from_fn(|leg| {
                    let y = side(leg) * layout.half_track;
                    let (front_z, _) = terrain.wheel_centre_envelope(front_x, y, radius);
                    let (leg_z, _) =
                        terrain.wheel_centre_envelope(joint_x + leg_x(parameters, leg), y, radius);
                    if parameters.preview.follow_front_axle {
                        front_z - leg_z
                    } else {
                        radius - leg_z
                    }
                })
            }
            Source::Trail(trail) => std::array::from_fn(|leg| {
                let behind = layout.front_axle_x - leg_x(parameters, leg);
                -trail.ground(distance - behind, side(leg))
            }),
            Source::Scanner(scanned) => match &scanned.start {
                // Before the first scan is filed the ground is unknown: nothing to follow.
                None => [0.0; LEG_COUNT],
                Some(start) => {
                    let raw = match window {
                        Some(window) => window.reference(parameters, distance),
                        None => mapped_reference(parameters, &scanned.map, distance),
                    };
                    std::array::from_fn(|leg| {
                        raw.get(leg).copied().unwrap_or(0.0)
                            - start.get(leg).copied().unwrap_or(0.0)
                    })
                }
            },
        }
    }

    /// The feed-forward wheel speeds (m/s) for the step of length `step` that follows the
    /// measurement: each leg is asked to reach, by the end of the step, its planned position x*
    /// (see the module documentation). The wheelbase preview plans on the samples committed so
    /// far (the newest one only matters ahead of the legs' wheels, which never look that far).
    pub fn request(
        &self,
        parameters: &LevelingParameters,
        measured: &Measurements,
        step: f64,
    ) -> [f64; LEG_COUNT] {
        // Top wheel speed of each leg: the speed limit through the slower of its two cylinders.
        let top_speed: [f64; LEG_COUNT] = std::array::from_fn(|leg| {
            let lengths = measured.cylinders.get(leg).copied().unwrap_or_default();
            let (per_lift, per_drop) = wheel_travel_per_stroke(parameters, &lengths);
            parameters.preview.rate_share * parameters.max_cylinder_speed * per_lift.min(per_drop)
        });
        let next = measured.distance + measured.speed * step;
        let samples = ((parameters.preview.horizon / step).ceil() as i64).clamp(0, MAX_WINDOW);
        let distance_at = |j: i64| next + measured.speed * (j as f64 * step);
        // The scanner preview reads the map under each wheel over the whole window: copied out
        // once, not per sample (2·samples + 1 references of six envelopes each).
        let window = match &self.source {
            Source::Scanner(Scanned {
                map,
                start: Some(_),
            }) => {
                let (first, last) = (distance_at(-samples), distance_at(samples));
                Some(WindowGround::new(
                    parameters,
                    map,
                    first.min(last),
                    first.max(last),
                ))
            }
            _ => None,
        };
        let mut upper = [f64::INFINITY; LEG_COUNT];
        let mut lower = [f64::NEG_INFINITY; LEG_COUNT];
        for j in -samples..=samples {
            let offset = j as f64 * step;
            let reference =
                self.reference_on(parameters, next + measured.speed * offset, window.as_ref());
            for (((u, l), r), v) in upper
                .iter_mut()
                .zip(lower.iter_mut())
                .zip(reference)
                .zip(top_speed)
            {
                *u = u.min(r + v * offset.abs());
                *l = l.max(r - v * offset.abs());
            }
        }
        std::array::from_fn(|leg| {
            let target = match (upper.get(leg), lower.get(leg)) {
                (Some(u), Some(l)) => 0.5 * (u + l),
                _ => 0.0,
            };
            let delivered = self.delivered.get(leg).copied().unwrap_or(0.0);
            (target - delivered) / step
        })
    }

    /// Commits a sample: the wheelbase preview records it (`elapsed` after the previous one),
    /// and what was actually commanded of `request` (the allocation's `scale`) is booked.
    pub fn commit(
        &mut self,
        parameters: &LevelingParameters,
        measured: &Measurements,
        elapsed: f64,
        request: Option<&[f64; LEG_COUNT]>,
        scale: f64,
        step: f64,
    ) {
        if let Source::Scanner(scanned) = &mut self.source {
            scanned
                .map
                .record(measured.distance, &measured.scan_left, &measured.scan_right);
            if scanned.start.is_none() {
                scanned.start = Some(mapped_reference(
                    parameters,
                    &scanned.map,
                    measured.distance,
                ));
            }
        }
        if let Source::Trail(trail) = &mut self.source {
            // At most the ring's capacity + 1 grid points (see `Trail::record`).
            let _filled = trail.record(
                &TrailSample {
                    distance: measured.distance,
                    rear_vz: measured.rear_vz,
                    rear_pitch: measured.rear_pitch,
                    rear_roll: measured.rear_roll,
                    joint_pitch: measured.joint_pitch,
                    joint_roll: measured.joint_roll,
                },
                elapsed,
            );
        }
        if let Some(request) = request {
            for (delivered, rate) in self.delivered.iter_mut().zip(request) {
                *delivered += rate * scale * step;
            }
        }
    }

    pub fn delivered(&self) -> &[f64; LEG_COUNT] {
        &self.delivered
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::terrain::Obstacle;

    fn parameters_with_obstacle_at(x: f64) -> LevelingParameters {
        let mut p = LevelingParameters::default();
        p.preview.enabled = true;
        p.preview.source = PreviewSource::Obstacle;
        p.preview.obstacle = Obstacle {
            start_x: x,
            ..Obstacle::default()
        };
        p
    }

    fn preview(p: &LevelingParameters) -> Preview {
        match Preview::new(p) {
            Some(preview) => preview,
            None => panic!("no preview"),
        }
    }

    #[test]
    fn the_reference_follows_the_front_axle_and_absorbs_each_legs_own_obstacle() {
        let p = parameters_with_obstacle_at(2.0);
        let preview = preview(&p);
        // Far before the obstacle: nothing to do.
        assert_eq!(preview.reference(&p, 0.0), [0.0; 4]);
        // Front axle on the plateau (x = 2.0 + 0.173 + 0.075): every leg extends by 100 mm.
        let on_top = preview.reference(&p, 2.25);
        for drop in on_top {
            assert!((drop - 0.1).abs() < 1e-12, "{drop}");
        }
        // The front legs' wheels (1.18 m behind the front axle) on the plateau while the front
        // axle is past the obstacle: the front legs retract by 100 mm, the rear ones stay.
        let later = preview.reference(&p, 2.25 + 1.18);
        assert!((later[0] + 0.1).abs() < 1e-12 && (later[1] + 0.1).abs() < 1e-12);
        assert!(later[2].abs() < 1e-12 && later[3].abs() < 1e-12);
    }

    #[test]
    fn the_window_ground_gives_the_maps_reference_to_the_bit() {
        let mut p = LevelingParameters::default();
        p.preview.enabled = true;
        p.preview.source = PreviewSource::Scanner;
        let mut map = ScanMap::new(p.preview.scanner_range, p.layout.front_axle_x);
        let ground = |track: usize, u: f64| {
            let block = if (4.0..4.3).contains(&u) { 0.1 } else { 0.0 };
            block + 0.02 * (2.0 * u + track as f64).sin()
        };
        let step = 0.0075;
        for k in 0..1600 {
            let distance = 0.005 * f64::from(k);
            let scan = |track: usize| -> [f64; crate::model::chassis::SCANNER_POINTS] {
                std::array::from_fn(|point| {
                    let ahead = p.preview.scanner_range * point as f64 / 15.0;
                    ground(track, distance + p.layout.front_axle_x + ahead)
                })
            };
            map.record(distance, &scan(0), &scan(1));
            // The window of a request at 0.42 and at 2 m/s, forwards and backwards.
            for speed in [0.42, 2.0, -1.0] {
                let samples = (p.preview.horizon / step).ceil() as i64;
                let at = |j: i64| distance + speed * (j as f64 * step);
                let (a, b) = (at(-samples), at(samples));
                let window = WindowGround::new(&p, &map, a.min(b), a.max(b));
                for j in -samples..=samples {
                    let direct = mapped_reference(&p, &map, at(j));
                    let windowed = window.reference(&p, at(j));
                    assert_eq!(
                        direct.map(f64::to_bits),
                        windowed.map(f64::to_bits),
                        "{k} {j}"
                    );
                }
            }
        }
    }

    #[test]
    fn a_half_width_obstacle_moves_only_the_left_legs() {
        let mut p = parameters_with_obstacle_at(2.0);
        p.preview.obstacle.full_width = false;
        let preview = preview(&p);
        let on_top = preview.reference(&p, 2.25);
        assert!((on_top[0] - 0.1).abs() < 1e-12 && (on_top[2] - 0.1).abs() < 1e-12);
        assert_eq!((on_top[1], on_top[3]), (0.0, 0.0));
    }

    #[test]
    fn the_servo_makes_up_for_a_saturated_step() {
        let p = LevelingParameters {
            preview: crate::model::controller::PreviewParameters {
                horizon: 0.0,
                ..parameters_with_obstacle_at(2.0).preview
            },
            ..LevelingParameters::default()
        };
        let mut preview = preview(&p);
        let step = 0.01;
        let measured = Measurements {
            distance: 2.25,
            ..Measurements::default()
        };
        let request = preview.request(&p, &measured, step);
        // Half delivered: the next request asks for the other half.
        preview.commit(&p, &measured, step, Some(&request), 0.5, step);
        let again = preview.request(&p, &measured, step);
        for (first, second) in request.iter().zip(again) {
            assert!((second - first / 2.0).abs() < 1e-9);
        }
        preview.commit(&p, &measured, step, Some(&again), 1.0, step);
        for delivered in preview.delivered() {
            assert!((delivered - 0.1).abs() < 1e-12);
        }
    }

    #[test]
    fn the_wheelbase_preview_replays_the_front_axle_path_for_each_leg() {
        let p = LevelingParameters {
            wheelbase_preview: true,
            ..LevelingParameters::default()
        };
        let mut preview = preview(&p);
        let h = 0.01;
        // J rises bodily by 50 mm between 1.0 and 1.1 m of travel (the front axle with it).
        let mut measured = Measurements::default();
        let mut last = [0.0; 4];
        for k in 0..=400 {
            measured.distance = 0.01 * k as f64;
            measured.rear_vz = if (100..110).contains(&k) { 0.5 } else { 0.0 };
            measured.speed = 1.0;
            last = preview.request(&p, &measured, h);
            preview.commit(&p, &measured, h, Some(&last), 1.0, h);
        }
        let _ = last;
        // At 4.0 m the front legs' wheels (1.18 m behind) are well past 1.1 m: retracted by
        // 50 mm. The rear legs' wheels are only at 1.1 m; their reference there is half-way.
        let delivered = preview.delivered();
        assert!((delivered[0] + 0.05).abs() < 2e-3, "{delivered:?}");
        assert!((delivered[1] + 0.05).abs() < 2e-3, "{delivered:?}");
        let at_rear = preview.reference(&p, 1.05 + 2.90);
        assert!((at_rear[2] + 0.025).abs() < 3e-3, "{at_rear:?}");
    }

    /// Follows the preview alone (everything delivered) at `speed` over the obstacle; returns the
    /// delivered drop of leg 1, its reference, and the top wheel speed, per step.
    fn follow(speed: f64) -> (Vec<f64>, Vec<f64>, f64) {
        let mut p = parameters_with_obstacle_at(2.0);
        // A window long enough for the whole ramp: the plan is then exactly rate limited.
        p.preview.horizon = 0.5;
        p.preview.rate_share = 0.8;
        let mut preview = preview(&p);
        let h = 0.0075;
        let mut measured = Measurements {
            speed,
            cylinders: [crate::model::chassis::Cylinders {
                lift: 0.25,
                drop: 0.38,
            }; LEG_COUNT],
            ..Measurements::default()
        };
        let (per_lift, per_drop) = wheel_travel_per_stroke(&p, &measured.cylinders[0]);
        let top = p.preview.rate_share * p.max_cylinder_speed * per_lift.min(per_drop);
        let (mut delivered, mut reference) = (Vec::new(), Vec::new());
        let steps = (4.0 / speed / h) as usize;
        for k in 0..steps {
            measured.distance = speed * h * k as f64;
            let request = preview.request(&p, &measured, h);
            preview.commit(&p, &measured, h, Some(&request), 1.0, h);
            delivered.push(preview.delivered()[0]);
            reference.push(preview.reference(&p, measured.distance + speed * h)[0]);
        }
        (delivered, reference, top)
    }

    #[test]
    fn the_plan_is_the_reference_when_slow_and_centred_when_fast() {
        // Slow: the ramp (0.2 m/s · tan 30° = 0.12 m/s) is within the legs' speed.
        let (delivered, reference, _) = follow(0.2);
        let worst = delivered
            .iter()
            .zip(&reference)
            .map(|(d, r)| (d - r).abs())
            .fold(0.0, f64::max);
        assert!(worst < 1e-9, "{worst}");
        // Fast: never faster than the top speed, moving before the reference does, and a worst
        // error well below that of a leg that merely chases the reference at its top speed.
        let h = 0.0075;
        let (delivered, reference, top) = follow(2.0);
        let mut previous = 0.0;
        for d in &delivered {
            assert!((d - previous).abs() <= top * h * (1.0 + 1e-9) + 1e-12);
            previous = *d;
        }
        let first_move = delivered.iter().position(|d| d.abs() > 1e-6);
        let first_need = reference.iter().position(|r| r.abs() > 1e-6);
        assert!(first_move < first_need, "{first_move:?} {first_need:?}");
        let mut chaser = 0.0_f64;
        let (mut worst_plan, mut worst_chase) = (0.0_f64, 0.0_f64);
        for (d, r) in delivered.iter().zip(&reference) {
            chaser += (r - chaser).clamp(-top * h, top * h);
            worst_plan = worst_plan.max((d - r).abs());
            worst_chase = worst_chase.max((chaser - r).abs());
        }
        assert!(worst_plan < 0.7 * worst_chase, "{worst_plan} {worst_chase}");
    }
}
