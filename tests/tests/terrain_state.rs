//! A serialized FMU state of ForestryChassis on a measured grid (`terrain.file` = "obstacle.asc",
//! issue 13) outlives the folder it was saved from: an importer unzips an FMU into a temporary
//! folder, and the state records the grid's resolved path there. Deserialized by an instance
//! whose own resources folder holds the same grid, the relative `terrain.file` is resolved there
//! and the run replays bit for bit; without a resources folder, or with a different grid there,
//! fmi2DeSerializeFMUstate fails naming the file.

use std::path::{Path, PathBuf};
use std::sync::Arc;

use fmu_tests::{Fmu, Instance, Status};

const CHASSIS: &str = "ForestryChassis";
const STEP: f64 = 0.0075;
/// Saved at 3 s, before the front wheels reach the obstacle (≈ 3.8 s at 0.42 m/s); the replay
/// runs over it to 5.25 s.
const BEFORE: usize = 400;
const AFTER: usize = 300;
const GRID: &str = "obstacle.asc";

/// A folder `<temp>/…-<name>/resources` holding `grid_text` as obstacle.asc, as an importer's
/// unzip folder; removed by [`Unzipped::remove`] or when dropped.
struct Unzipped {
    root: PathBuf,
}

impl Unzipped {
    fn new(name: &str, grid_text: &str) -> Self {
        let root =
            std::env::temp_dir().join(format!("fmu-terrain-state-{}-{name}", std::process::id()));
        let resources = root.join("resources");
        std::fs::create_dir_all(&resources).expect("create the unzip folder");
        std::fs::write(resources.join(GRID), grid_text).expect("write the grid");
        Self { root }
    }

    fn uri(&self) -> String {
        format!("file://{}", self.root.join("resources").display())
    }

    fn remove(&self) {
        std::fs::remove_dir_all(&self.root).expect("remove the unzip folder");
    }
}

impl Drop for Unzipped {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.root);
    }
}

fn shipped_grid(fmu: &Fmu) -> String {
    std::fs::read_to_string(fmu.tree.join("resources").join(GRID)).expect("the shipped grid")
}

/// An instance with `resource_location`, initialized (unless `on_grid` is false: defaults)
/// with the legs locked, no built-in obstacle and `terrain.file` = "obstacle.asc".
fn instance(
    fmu: &Arc<Fmu>,
    name: &str,
    resource_location: Option<String>,
    on_grid: bool,
) -> Instance {
    let mut args = fmu.default_args(name);
    args.resource_location = resource_location;
    let attempt = fmu.try_instantiate(&args);
    let mut instance = attempt
        .instance
        .unwrap_or_else(|| panic!("fmi2Instantiate returned NULL:\n{}", attempt.log.dump()));
    instance.initialize_with(Some(10.0), |instance| {
        if on_grid {
            let legs = instance.vr("legs.mode");
            assert_eq!(instance.set_integer(&[legs], &[0]), Status::Ok);
            assert_eq!(instance.set("obstacle.height", 0.0), Status::Ok);
            let file = instance.vr("terrain.file");
            assert_eq!(instance.set_string(&[file], &[GRID]), Status::Ok);
        }
    });
    instance
}

/// `count` steps from step `first`: the bits of joint pitch, rear-frame height and the front
/// wheels' ground heights at each communication point.
fn steps(instance: &mut Instance, first: usize, count: usize) -> Vec<[u64; 4]> {
    let names = [
        "joint.pitch",
        "rearFrame.z",
        "wheel[1].groundHeight",
        "wheel[2].groundHeight",
    ];
    (first..first + count)
        .map(|index| {
            let status = instance.do_step(index as f64 * STEP, STEP);
            assert_eq!(status, Status::Ok, "{}", instance.log().dump());
            let values = instance.reals(&names);
            std::array::from_fn(|k| values.get(k).map_or(u64::MAX, |v| v.to_bits()))
        })
        .collect()
}

/// The state after `BEFORE` steps on the grid of `folder`, serialized, and the `AFTER` steps
/// the saving instance then runs.
fn saved_in(fmu: &Arc<Fmu>, folder: &Unzipped) -> (Vec<u8>, Vec<[u64; 4]>) {
    let mut saver = instance(fmu, "saver", Some(folder.uri()), true);
    steps(&mut saver, 0, BEFORE);
    let (status, mut state) = saver.get_fmu_state();
    assert_eq!(status, Status::Ok);
    let bytes = saver.serialize(state);
    assert_eq!(saver.free_fmu_state(&mut state), Status::Ok);
    let continued = steps(&mut saver, BEFORE, AFTER);
    (bytes, continued)
}

#[test]
fn a_state_saved_from_a_removed_unzip_folder_replays_from_this_instances_resources() {
    let fmu = Fmu::open(CHASSIS);
    let folder = Unzipped::new("removed", &shipped_grid(&fmu));
    let (bytes, continued) = saved_in(&fmu, &folder);
    // The wheels cross the grid's obstacle in the replayed part.
    let peak_ground = continued
        .iter()
        .map(|row| f64::from_bits(row[2]))
        .fold(0.0, f64::max);
    assert!(
        peak_ground > 0.09,
        "front wheel's ground height {peak_ground}"
    );
    folder.remove();
    assert!(!Path::new(&folder.root).exists());

    let mut restored = instance(&fmu, "restored", Some(fmu.resource_uri()), true);
    let (status, mut state) = restored.deserialize(&bytes);
    assert_eq!(status, Status::Ok, "{}", restored.log().dump());
    assert_eq!(restored.set_fmu_state(state), Status::Ok);
    assert_eq!(restored.free_fmu_state(&mut state), Status::Ok);
    let replayed = steps(&mut restored, BEFORE, AFTER);
    assert!(
        replayed == continued,
        "the replay differs from step {:?} on",
        replayed.iter().zip(&continued).position(|(a, b)| a != b)
    );
}

#[test]
fn without_the_grid_in_this_instances_resources_deserializing_fails_naming_the_file() {
    let fmu = Fmu::open(CHASSIS);
    let folder = Unzipped::new("refused", &shipped_grid(&fmu));
    let (bytes, _) = saved_in(&fmu, &folder);
    folder.remove();

    // No resources folder at all.
    let mut bare = instance(&fmu, "no resources", None, false);
    let (status, _) = bare.deserialize(&bytes);
    bare.assert_error(status, &["terrain.file", GRID, "cannot be rebuilt"]);

    // A different grid under the same name.
    let other = Unzipped::new(
        "other grid",
        "ncols 2\nnrows 2\nxllcorner 0\nyllcorner 0\ncellsize 1\n0 0\n0 0\n",
    );
    let mut elsewhere = instance(&fmu, "other grid", Some(other.uri()), false);
    let (status, _) = elsewhere.deserialize(&bytes);
    elsewhere.assert_error(status, &["terrain.file", "differs", "fingerprint"]);
}
