//! CDR encoding of the message structs: the serialized payload a DDS publisher (rustdds,
//! ros2-client) puts on the wire and rosbag2 stores in a bag.
//!
//! Layout (OMG CDR, XCDR1, little-endian): a 4-byte encapsulation header `00 01 00 00`
//! (`CDR_LE`, options 0), then the fields in declaration order, each primitive aligned to its
//! size (1, 2, 4 or 8 bytes) counted from the end of the header. A string is a `u32` length
//! including the terminating NUL, the bytes, then the NUL. A sequence is a `u32` element count,
//! then the elements. Nested structs add no alignment of their own.

use byteorder::LittleEndian;
use serde::{de::DeserializeOwned, Serialize};

use super::BagError;
use crate::msgs::RosMessage;

/// The encapsulation header of little-endian plain CDR.
pub const CDR_LE_HEADER: [u8; 4] = [0x00, 0x01, 0x00, 0x00];

/// Encodes `msg` into `out` (cleared first): header, then the CDR body. Reusing `out`
/// avoids an allocation per message.
pub fn encode_into<T: RosMessage + Serialize>(msg: &T, out: &mut Vec<u8>) -> Result<(), BagError> {
    out.clear();
    out.extend_from_slice(&CDR_LE_HEADER);
    // The serializer counts alignment from its own first byte, i.e. after the header.
    cdr_encoding::to_writer::<T, LittleEndian, _>(&mut *out, msg).map_err(|e| BagError::Cdr {
        type_name: T::TYPE_NAME.to_string(),
        reason: e.to_string(),
    })
}

/// Encodes `msg` into a new buffer.
pub fn encode<T: RosMessage + Serialize>(msg: &T) -> Result<Vec<u8>, BagError> {
    let mut out = Vec::new();
    encode_into(msg, &mut out)?;
    Ok(out)
}

/// Decodes CDR bytes (with their encapsulation header) into a `T`. Only little-endian plain
/// CDR is accepted; trailing padding after the last field is allowed.
pub fn decode<T: RosMessage + DeserializeOwned>(bytes: &[u8]) -> Result<T, BagError> {
    let header = bytes.get(..4).ok_or_else(|| BagError::Encapsulation {
        type_name: T::TYPE_NAME.to_string(),
        found: bytes.to_vec(),
    })?;
    if header[..2] != CDR_LE_HEADER[..2] {
        return Err(BagError::Encapsulation {
            type_name: T::TYPE_NAME.to_string(),
            found: header.to_vec(),
        });
    }
    let (value, _used) =
        cdr_encoding::from_bytes::<T, LittleEndian>(&bytes[4..]).map_err(|e| BagError::Cdr {
            type_name: T::TYPE_NAME.to_string(),
            reason: e.to_string(),
        })?;
    Ok(value)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::msgs::{AccelerationBlock, GearboxState, Header, TachoPulses, Time};

    /// Hand-written CDR body builder: the reference the serde encoder is checked against.
    /// Alignment is counted from the start of the body, as the spec says.
    struct Hand(Vec<u8>);

    impl Hand {
        fn new() -> Self {
            Hand(Vec::new())
        }
        fn align(&mut self, n: usize) {
            while !self.0.len().is_multiple_of(n) {
                self.0.push(0);
            }
        }
        fn u32(&mut self, v: u32) {
            self.align(4);
            self.0.extend_from_slice(&v.to_le_bytes());
        }
        fn i32(&mut self, v: i32) {
            self.align(4);
            self.0.extend_from_slice(&v.to_le_bytes());
        }
        fn u64(&mut self, v: u64) {
            self.align(8);
            self.0.extend_from_slice(&v.to_le_bytes());
        }
        fn f64(&mut self, v: f64) {
            self.align(8);
            self.0.extend_from_slice(&v.to_le_bytes());
        }
        fn f32(&mut self, v: f32) {
            self.align(4);
            self.0.extend_from_slice(&v.to_le_bytes());
        }
        fn string(&mut self, s: &str) {
            self.u32(s.len() as u32 + 1);
            self.0.extend_from_slice(s.as_bytes());
            self.0.push(0);
        }
        fn header(&mut self, h: &Header) {
            self.i32(h.stamp.sec);
            self.u32(h.stamp.nanosec);
            self.string(&h.frame_id);
        }
        fn with_encapsulation(self) -> Vec<u8> {
            let mut v = CDR_LE_HEADER.to_vec();
            v.extend(self.0);
            v
        }
    }

    fn header(frame: &str) -> Header {
        Header {
            stamp: Time {
                sec: 7,
                nanosec: 123_456_789,
            },
            frame_id: frame.to_string(),
        }
    }

    fn text(n: usize) -> String {
        "abcdefgh".chars().cycle().take(n).collect()
    }

    fn accel(frame: usize, id: usize, unit: usize, n: usize) -> AccelerationBlock {
        AccelerationBlock {
            header: header(&text(frame)),
            sensor_id: text(id),
            sample_rate: 51_200.0,
            first_sample_index: 0x0102_0304_0506_0708,
            unit: text(unit),
            sensitivity: 0.010_197,
            samples: (0..n).map(|i| i as f32 * 0.5 - 1.0).collect(),
        }
    }

    fn accel_by_hand(m: &AccelerationBlock) -> Vec<u8> {
        let mut h = Hand::new();
        h.header(&m.header);
        h.string(&m.sensor_id);
        h.f64(m.sample_rate);
        h.u64(m.first_sample_index);
        h.string(&m.unit);
        h.f64(m.sensitivity);
        h.u32(m.samples.len() as u32);
        for &s in &m.samples {
            h.f32(s);
        }
        h.with_encapsulation()
    }

    const LENGTHS: [usize; 5] = [0, 1, 3, 4, 5];
    const SIZES: [usize; 3] = [0, 1, 3];

    #[test]
    fn header_bytes_are_exact() {
        // Time 7 s 123456789 ns, frame "ab": 4 + 4 + 4 + 3 bytes, no padding.
        let h = header("ab");
        let bytes = encode(&h).unwrap();
        assert_eq!(
            bytes,
            [
                0x00, 0x01, 0x00, 0x00, // encapsulation
                0x07, 0x00, 0x00, 0x00, // sec
                0x15, 0xcd, 0x5b, 0x07, // nanosec = 123456789
                0x03, 0x00, 0x00, 0x00, // length incl. NUL
                b'a', b'b', 0x00,
            ]
        );
    }

    #[test]
    fn acceleration_block_small_literal() {
        // frame "", sensor "s", unit "m", one sample 1.5: every pad spelled out.
        let m = AccelerationBlock {
            header: Header {
                stamp: Time { sec: 1, nanosec: 2 },
                frame_id: String::new(),
            },
            sensor_id: "s".into(),
            sample_rate: 1.0,
            first_sample_index: 3,
            unit: "m".into(),
            sensitivity: 2.0,
            samples: vec![1.5],
        };
        #[rustfmt::skip]
        let expected: Vec<u8> = vec![
            0, 1, 0, 0,
            1, 0, 0, 0,             // 0: sec
            2, 0, 0, 0,             // 4: nanosec
            1, 0, 0, 0, 0,          // 8: frame_id "" (length 1, NUL)
            0, 0, 0,                // 13: pad to 16
            2, 0, 0, 0, b's', 0,    // 16: sensor_id "s"
            0, 0,                   // 22: pad to 24
            0, 0, 0, 0, 0, 0, 0xf0, 0x3f, // 24: sample_rate 1.0
            3, 0, 0, 0, 0, 0, 0, 0, // 32: first_sample_index
            2, 0, 0, 0, b'm', 0,    // 40: unit "m"
            0, 0,                   // 46: pad to 48
            0, 0, 0, 0, 0, 0, 0, 0x40, // 48: sensitivity 2.0
            1, 0, 0, 0,             // 56: sample count
            0, 0, 0xc0, 0x3f,       // 60: 1.5f32
        ];
        assert_eq!(encode(&m).unwrap(), expected);
    }

    #[test]
    fn acceleration_block_matches_hand_encoding_for_all_alignments() {
        for &f in &LENGTHS {
            for &s in &LENGTHS {
                for &u in &LENGTHS {
                    for &n in &SIZES {
                        let m = accel(f, s, u, n);
                        let bytes = encode(&m).unwrap();
                        assert_eq!(
                            bytes,
                            accel_by_hand(&m),
                            "frame {f} sensor {s} unit {u} n {n}"
                        );
                        assert_eq!(decode::<AccelerationBlock>(&bytes).unwrap(), m);
                    }
                }
            }
        }
    }

    #[test]
    fn tacho_pulses_matches_hand_encoding() {
        for &f in &LENGTHS {
            for &s in &LENGTHS {
                for &n in &SIZES {
                    let m = TachoPulses {
                        header: header(&text(f)),
                        shaft: text(s),
                        pulses_per_rev: 1,
                        pulse_times: (0..n)
                            .map(|i| Time::from_nanos(i as u64 * 1_500_000_001))
                            .collect(),
                    };
                    let mut h = Hand::new();
                    h.header(&m.header);
                    h.string(&m.shaft);
                    h.u32(m.pulses_per_rev);
                    h.u32(n as u32);
                    for t in &m.pulse_times {
                        h.i32(t.sec);
                        h.u32(t.nanosec);
                    }
                    let bytes = encode(&m).unwrap();
                    assert_eq!(bytes, h.with_encapsulation(), "frame {f} shaft {s} n {n}");
                    assert_eq!(decode::<TachoPulses>(&bytes).unwrap(), m);
                }
            }
        }
    }

    #[test]
    fn gearbox_state_matches_hand_encoding() {
        for &f in &LENGTHS {
            for &s in &LENGTHS {
                let m = GearboxState {
                    header: header(&text(f)),
                    pinion_speed_rpm: 1500.0,
                    wheel_speed_rpm: 1000.5,
                    wear_cycles: 1e6,
                    mesh_frequency_hz: 450.0,
                    mesh_stiffness_n_per_m: 3.1e8,
                    dynamic_transmission_error_m: -1.25e-6,
                    mesh_force_n: 2_500.0,
                    friction_coefficient: 0.05,
                    motion: text(s),
                    period: 2,
                };
                let mut h = Hand::new();
                h.header(&m.header);
                for v in [
                    m.pinion_speed_rpm,
                    m.wheel_speed_rpm,
                    m.wear_cycles,
                    m.mesh_frequency_hz,
                    m.mesh_stiffness_n_per_m,
                    m.dynamic_transmission_error_m,
                    m.mesh_force_n,
                    m.friction_coefficient,
                ] {
                    h.f64(v);
                }
                h.string(&m.motion);
                h.u32(m.period);
                let bytes = encode(&m).unwrap();
                assert_eq!(bytes, h.with_encapsulation(), "frame {f} motion {s}");
                assert_eq!(decode::<GearboxState>(&bytes).unwrap(), m);
            }
        }
    }

    #[test]
    fn decode_rejects_bad_input_without_panicking() {
        let good = encode(&accel(3, 4, 5, 3)).unwrap();
        assert!(matches!(
            decode::<AccelerationBlock>(&good[..2]),
            Err(BagError::Encapsulation { .. })
        ));
        let mut big_endian = good.clone();
        big_endian[1] = 0x00;
        assert!(matches!(
            decode::<AccelerationBlock>(&big_endian),
            Err(BagError::Encapsulation { .. })
        ));
        for cut in 4..good.len() {
            assert!(
                decode::<AccelerationBlock>(&good[..cut]).is_err(),
                "cut at {cut}"
            );
        }
    }
}
