//! The byte format of a serialized FMU state.
//!
//! ```text
//! magic "FCLWFMU\0" | format version u32 | GUID length u16 | GUID bytes | payload length u64 |
//! FNV-1a-64 checksum of the payload u64 | payload (postcard encoding of the snapshot)
//! ```
//! All integers little-endian. Bytes from another FMU (GUID), another format version, truncated or
//! corrupted bytes are refused with a message; nothing is decoded before every check has passed.
//! postcard writes an `f64` as its 8 IEEE bytes, so a restored state is bit for bit the saved one.

use serde::{de::DeserializeOwned, Serialize};

const MAGIC: [u8; 8] = *b"FCLWFMU\0";
/// 2 since session 3: `LegPose` gained `along_leg` and `Chassis` its mass constants, so version-1
/// payloads would decode at the wrong positions. 3 since issue 12: `ForestryChassis` carries the
/// step-error tolerance an importer passed to fmi2SetupExperiment. 4 since issues 13, 14 and 16 (one
/// release): the chassis state carries the whole-body vibration meter, the wheel spins, the
/// straddling sub-step and the last step's inputs, the inputs the port values, the parameters the
/// seat, crane, spin-inertia and terrain values. 5 since issues 14, 15, 16 and 18 (one
/// release, after main 686dd19 wrote 4): every state records the interface its instance was made
/// for (Model Exchange or Co-Simulation), the chassis state the force-driven legs' coordinates
/// (`leg_coordinates`) and its parameters `solver.mode`, the leg inertias and end stops, the
/// scanner settings and the controller its preview scan map (the chassis also the Model Exchange
/// quaternion as the importer set it, with a new GUID); the chassis' and the controller's GUIDs did not
/// change with it, so only this number refuses their version-4 states. postcard is positional: the `serde(default)` of new fields does not make older
/// payloads decode, this version number refuses them.
const FORMAT_VERSION: u32 = 5;

/// FNV-1a, 64 bit: a cheap checksum against accidental corruption (not against tampering).
fn checksum(bytes: &[u8]) -> u64 {
    bytes.iter().fold(0xcbf2_9ce4_8422_2325_u64, |hash, &byte| {
        (hash ^ u64::from(byte)).wrapping_mul(0x0000_0100_0000_01b3)
    })
}

/// Encode `value` of the FMU with `guid`.
pub fn encode<T: Serialize>(guid: &str, value: &T) -> Result<Vec<u8>, String> {
    let payload =
        postcard::to_stdvec(value).map_err(|e| format!("the state cannot be encoded: {e}"))?;
    let guid_length = u16::try_from(guid.len()).map_err(|_| "the GUID is too long".to_owned())?;
    let mut bytes = Vec::with_capacity(8 + 4 + 2 + guid.len() + 16 + payload.len());
    bytes.extend_from_slice(&MAGIC);
    bytes.extend_from_slice(&FORMAT_VERSION.to_le_bytes());
    bytes.extend_from_slice(&guid_length.to_le_bytes());
    bytes.extend_from_slice(guid.as_bytes());
    bytes.extend_from_slice(&(payload.len() as u64).to_le_bytes());
    bytes.extend_from_slice(&checksum(&payload).to_le_bytes());
    bytes.extend_from_slice(&payload);
    Ok(bytes)
}

/// A cursor that refuses to read past the end.
struct Reader<'a> {
    bytes: &'a [u8],
}

impl<'a> Reader<'a> {
    fn take(&mut self, count: usize, what: &str) -> Result<&'a [u8], String> {
        if self.bytes.len() < count {
            return Err(format!("the serialized state is truncated (in its {what})"));
        }
        let (head, tail) = self.bytes.split_at(count);
        self.bytes = tail;
        Ok(head)
    }

    fn array<const N: usize>(&mut self, what: &str) -> Result<[u8; N], String> {
        let mut out = [0u8; N];
        out.copy_from_slice(self.take(N, what)?);
        Ok(out)
    }
}

/// Decode bytes written by [`encode`] for the FMU with `guid`.
pub fn decode<T: DeserializeOwned>(guid: &str, bytes: &[u8]) -> Result<T, String> {
    let mut reader = Reader { bytes };
    if reader.array::<8>("header")? != MAGIC {
        return Err("these bytes are not a serialized state of this project's FMUs".to_owned());
    }
    let version = u32::from_le_bytes(reader.array("header")?);
    if version != FORMAT_VERSION {
        return Err(format!(
            "serialized state format version {version} is not the supported version {FORMAT_VERSION}"
        ));
    }
    let guid_length = usize::from(u16::from_le_bytes(reader.array("header")?));
    let stored_guid = reader.take(guid_length, "GUID")?;
    if stored_guid != guid.as_bytes() {
        return Err(format!(
            "the serialized state belongs to the FMU with GUID `{}`, not to this one (`{guid}`)",
            String::from_utf8_lossy(stored_guid)
        ));
    }
    let payload_length = u64::from_le_bytes(reader.array("header")?);
    let stored_checksum = u64::from_le_bytes(reader.array("header")?);
    let payload_length = usize::try_from(payload_length)
        .map_err(|_| "the serialized state declares an impossible length".to_owned())?;
    if reader.bytes.len() != payload_length {
        return Err(format!(
            "the serialized state is {} bytes long but declares {payload_length} bytes of data",
            reader.bytes.len()
        ));
    }
    if checksum(reader.bytes) != stored_checksum {
        return Err("the serialized state is corrupted (checksum mismatch)".to_owned());
    }
    postcard::from_bytes(reader.bytes)
        .map_err(|e| format!("the serialized state cannot be decoded: {e}"))
}

#[cfg(test)]
mod tests {
    use super::*;

    const GUID: &str = "{00000000-0000-0000-0000-000000000001}";

    #[test]
    fn round_trip_is_bit_exact() {
        let value = (0.1_f64 + 0.2, -0.0_f64, f64::MIN_POSITIVE / 3.0, 42_u32);
        let bytes = encode(GUID, &value).unwrap();
        let back: (f64, f64, f64, u32) = decode(GUID, &bytes).unwrap();
        assert_eq!(value.0.to_bits(), back.0.to_bits());
        assert_eq!(value.1.to_bits(), back.1.to_bits());
        assert_eq!(value.2.to_bits(), back.2.to_bits());
        assert_eq!(value.3, back.3);
    }

    #[test]
    fn an_empty_payload_round_trips() {
        // The header then ends exactly at the end of the bytes: reading the last field must not
        // count as a truncation (a mutant `<=` in `Reader::take` survived without this case).
        let bytes = encode(GUID, &()).unwrap();
        assert!(decode::<()>(GUID, &bytes).is_ok());
        let mut reader = Reader { bytes: &bytes };
        assert_eq!(reader.take(bytes.len(), "all").unwrap().len(), bytes.len());
        assert!(reader.take(1, "more").is_err());
    }

    #[test]
    fn refuses_bad_bytes() {
        let bytes = encode(GUID, &(1.0_f64, 2.0_f64)).unwrap();
        for cut in 0..bytes.len() {
            assert!(
                decode::<(f64, f64)>(GUID, &bytes[..cut]).is_err(),
                "truncated at {cut}"
            );
        }
        for position in 0..bytes.len() {
            let mut corrupted = bytes.clone();
            corrupted[position] ^= 0x40;
            assert!(
                decode::<(f64, f64)>(GUID, &corrupted).is_err(),
                "flipped byte {position}"
            );
        }
        assert!(decode::<(f64, f64)>("{other}", &bytes).is_err());
        assert!(decode::<(f64, f64)>(GUID, b"garbage garbage garbage garbage").is_err());
    }

    /// A state written by main 686dd19 (format 4: no interface record, no leg coordinates, no
    /// `solver.mode`) is refused by its version, with a message, before any decoding: postcard
    /// would read its fields at the wrong positions.
    #[test]
    fn refuses_the_previous_release_format() {
        assert_eq!(FORMAT_VERSION, 5);
        let mut bytes = encode(GUID, &(1.0_f64, 2.0_f64)).unwrap();
        bytes[8..12].copy_from_slice(&4_u32.to_le_bytes());
        let error = decode::<(f64, f64)>(GUID, &bytes).unwrap_err();
        assert!(
            error.contains("format version 4 is not the supported version 5"),
            "{error}"
        );
    }
}
