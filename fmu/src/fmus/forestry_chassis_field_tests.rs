//! The outputs the shell reads at their field offsets (issue 16, `real_output_field`): each
//! name reads the field it is documented as, through the shell's own path (`read_reals`), in a
//! model whose outputs differ from each other (P3 over the obstacle).

use super::*;
use crate::fmi2::instance::fresh_model;
use crate::fmi2::{Access, Severity};

struct Quiet;

impl Diagnostics for Quiet {
    fn report(&mut self, _severity: Severity, _message: &str) {}
}

/// P3 over the obstacle, 300 steps of 7.5 ms in (the front wheels on it).
fn stepped() -> ForestryChassis {
    let mut model = fresh_model::<ForestryChassis>();
    model.initialize(&mut Quiet).unwrap();
    for _ in 0..300 {
        model.advance(0.0, 0.0075, &mut Quiet).unwrap();
    }
    model.update_outputs();
    model
}

/// Each field output, by name, and its field.
fn fields(o: &mut ChassisOutputs) -> Vec<(String, &mut f64)> {
    let ChassisOutputs {
        front_frame,
        rear_frame,
        joint_yaw,
        joint_pitch,
        joint_roll,
        speed,
        legs,
        wheels,
        distance,
        schedule_time,
        comfort,
        lateral_load_transfer,
        ..
    } = o;
    let mut rows: Vec<(String, &mut f64)> = Vec::new();
    for (prefix, f) in [("frontFrame", front_frame), ("rearFrame", rear_frame)] {
        let FrameOutputs {
            x,
            y,
            z,
            az,
            vz,
            roll,
            pitch,
            yaw,
        } = f;
        for (name, value) in [
            ("x", x),
            ("y", y),
            ("z", z),
            ("az", az),
            ("vz", vz),
            ("roll", roll),
            ("pitch", pitch),
            ("yaw", yaw),
        ] {
            rows.push((format!("{prefix}.{name}"), value));
        }
    }
    for (name, value) in [
        ("joint.yaw", joint_yaw),
        ("joint.pitch", joint_pitch),
        ("joint.roll", joint_roll),
        ("speed", speed),
        ("distance", distance),
        ("legs.scheduleTime", schedule_time),
        ("stability.lateralLoadTransfer", lateral_load_transfer),
    ] {
        rows.push((name.to_owned(), value));
    }
    for (leg, l) in legs.iter_mut().enumerate() {
        let i = leg + 1;
        rows.push((format!("leg[{i}].liftCylinder.length"), &mut l.lift_length));
        rows.push((format!("leg[{i}].dropCylinder.length"), &mut l.drop_length));
        rows.push((format!("leg[{i}].liftCylinder.force"), &mut l.lift_force));
        rows.push((format!("leg[{i}].dropCylinder.force"), &mut l.drop_force));
        rows.push((
            format!("leg[{i}].liftCylinder.lengthRate"),
            &mut l.lift_rate,
        ));
        rows.push((
            format!("leg[{i}].dropCylinder.lengthRate"),
            &mut l.drop_rate,
        ));
    }
    for (wheel, w) in wheels.iter_mut().enumerate() {
        let i = wheel + 1;
        rows.push((format!("wheel[{i}].normalForce"), &mut w.normal_force));
        rows.push((format!("wheel[{i}].groundHeight"), &mut w.ground_height));
        rows.push((
            format!("wheel[{i}].angularVelocity"),
            &mut w.angular_velocity,
        ));
    }
    let [seat_x, seat_y, seat_z] = &mut comfort.seat;
    let [front, rear] = &mut comfort.vertical;
    for (name, value) in [
        ("comfort.seat.awx", &mut seat_x.rms),
        ("comfort.seat.awy", &mut seat_y.rms),
        ("comfort.seat.awz", &mut seat_z.rms),
        ("comfort.seat.av", &mut comfort.seat_vector_sum),
        ("comfort.seat.vdvz", &mut seat_z.vdv),
        ("comfort.seat.mtvvz", &mut seat_z.mtvv),
        ("comfort.frontFrame.awz", &mut front.rms),
        ("comfort.rearFrame.awz", &mut rear.rms),
        ("comfort.frontFrame.mtvvz", &mut front.mtvv),
        ("comfort.rearFrame.mtvvz", &mut rear.mtvv),
    ] {
        rows.push((name.to_owned(), value));
    }
    rows
}

#[test]
fn every_field_output_reads_its_own_field_through_the_shells_path() {
    let mut model = stepped();
    let table = ForestryChassis::variables();
    // Every field a value of its own (a wrong offset reads another's).
    let names: Vec<String> = fields(&mut model.outputs)
        .into_iter()
        .enumerate()
        .map(|(index, (name, value))| {
            *value = 0.5 + index as f64;
            name
        })
        .collect();
    let vrs: Vec<u32> = names
        .iter()
        .map(|name| {
            table
                .by_name(name)
                .unwrap_or_else(|| panic!("no variable {name}"))
                .decl
                .value_reference
        })
        .collect();
    // All at once, and one by one in reverse: the same values; the getters agree.
    let mut values = vec![f64::NAN; vrs.len()];
    assert_eq!(table.read_reals(&model, &vrs, &mut values), Ok(()));
    for (index, (name, read)) in names.iter().zip(&values).enumerate() {
        assert_eq!(*read, 0.5 + index as f64, "{name}");
    }
    for (index, (name, vr)) in names.iter().zip(&vrs).enumerate().rev() {
        let mut one = [f64::NAN];
        assert_eq!(table.read_reals(&model, &[*vr], &mut one), Ok(()));
        assert_eq!(one[0], 0.5 + index as f64, "{name} alone");
        let getter = match table.get(*vr).map(|v| &v.access) {
            Some(Access::Real(get, _)) => get(&model),
            _ => f64::NAN,
        };
        assert_eq!(getter, one[0], "{name}'s getter");
    }
}

#[test]
fn a_read_stops_at_an_unknown_or_non_real_variable_with_its_reference() {
    let model = stepped();
    let table = ForestryChassis::variables();
    let vr = |name: &str| table.by_name(name).map(|v| v.decl.value_reference);
    let (Some(speed), Some(contact), Some(scan)) = (
        vr("speed"),
        vr("wheel[1].contact"),
        vr("scanner.left.height[2]"),
    ) else {
        panic!("a variable of the test is missing");
    };
    let unknown = table.len() as u32;
    // A field, a getter (the scan) and then a Boolean: the first two written, then refused.
    let mut values = [f64::NAN; 4];
    assert_eq!(
        table.read_reals(&model, &[speed, scan, contact, speed], &mut values),
        Err(contact)
    );
    assert_eq!(values[0].to_bits(), model.outputs.speed.to_bits());
    assert_eq!(values[1].to_bits(), model.scan().left[2].to_bits());
    assert!(values[2].is_nan() && values[3].is_nan());
    assert_eq!(
        table.read_reals(&model, &[speed, unknown], &mut values),
        Err(unknown)
    );
}
