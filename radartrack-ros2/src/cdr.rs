//! CDR encoding of the messages, as a ROS 2 middleware puts them on the wire and in MCAP files: a 4-byte
//! encapsulation header (`00 01 00 00`, plain CDR little endian) and the message in XCDR1, aligned from the
//! byte after the header. The serializer is `cdr-encoding`, the one RustDDS uses to publish, so a message
//! has one encoding whether it goes to DDS or into a file.

use serde::{Serialize, de::DeserializeOwned};

/// The encapsulation header of little-endian plain CDR.
pub const CDR_LE_HEADER: [u8; 4] = [0x00, 0x01, 0x00, 0x00];

/// A message that could not be encoded or decoded.
#[derive(Debug, thiserror::Error)]
#[error("CDR: {0}")]
pub struct CdrError(String);

/// Appends the encapsulation header and the CDR encoding of `message` to `out`.
///
/// # Errors
///
/// When the serializer refuses the message (a sequence longer than `u32::MAX`).
pub fn encode_into<T: Serialize>(message: &T, out: &mut Vec<u8>) -> Result<(), CdrError> {
    out.extend_from_slice(&CDR_LE_HEADER);
    let body = cdr_encoding::to_vec::<T, byteorder::LittleEndian>(message)
        .map_err(|e| CdrError(e.to_string()))?;
    out.extend_from_slice(&body);
    Ok(())
}

/// The encapsulation header and CDR encoding of `message`.
///
/// # Errors
///
/// As [`encode_into`].
pub fn encode<T: Serialize>(message: &T) -> Result<Vec<u8>, CdrError> {
    let mut out = Vec::new();
    encode_into(message, &mut out)?;
    Ok(out)
}

/// Decodes a message with its encapsulation header (little-endian plain CDR only).
///
/// # Errors
///
/// A missing or other header, or bytes that are not a `T`.
pub fn decode<T: DeserializeOwned>(bytes: &[u8]) -> Result<T, CdrError> {
    let body = bytes.strip_prefix(&CDR_LE_HEADER).ok_or_else(|| {
        CdrError(format!(
            "expected the little-endian CDR header 00 01 00 00, got {:02x?}",
            bytes.get(..4).unwrap_or(bytes)
        ))
    })?;
    cdr_encoding::from_bytes::<T, byteorder::LittleEndian>(body)
        .map(|(message, _)| message)
        .map_err(|e| CdrError(e.to_string()))
}

#[cfg(test)]
#[allow(clippy::float_cmp, reason = "decoded values are the encoded ones, bit for bit")]
mod tests {
    //! Byte-exact layouts, computed by hand from the XCDR1 rules: primitives aligned to their size from
    //! the byte after the header, strings as u32 length (with the NUL) + bytes + NUL, sequences as u32
    //! count + elements, fixed arrays without a count.

    use super::*;
    use crate::msg::*;

    /// Little-endian bytes of a list of values, as the hand computation writes them.
    #[derive(Default)]
    struct Bytes(Vec<u8>);

    impl Bytes {
        fn pad_to(mut self, align: usize) -> Self {
            while !self.0.len().is_multiple_of(align) {
                self.0.push(0);
            }
            self
        }
        fn u8(mut self, v: u8) -> Self {
            self.0.push(v);
            self
        }
        fn u32(mut self, v: u32) -> Self {
            self = self.pad_to(4);
            self.0.extend_from_slice(&v.to_le_bytes());
            self
        }
        fn i32(mut self, v: i32) -> Self {
            self = self.pad_to(4);
            self.0.extend_from_slice(&v.to_le_bytes());
            self
        }
        fn f64(mut self, v: f64) -> Self {
            self = self.pad_to(8);
            self.0.extend_from_slice(&v.to_le_bytes());
            self
        }
        fn string(mut self, s: &str) -> Self {
            self = self.u32(u32::try_from(s.len() + 1).unwrap());
            self.0.extend_from_slice(s.as_bytes());
            self.0.push(0);
            self
        }
        fn raw(mut self, b: &[u8]) -> Self {
            self.0.extend_from_slice(b);
            self
        }
        fn done(self) -> Vec<u8> {
            let mut out = CDR_LE_HEADER.to_vec();
            out.extend(self.0);
            out
        }
    }

    fn header() -> Header {
        Header { stamp: Time { sec: 7, nanosec: 9 }, frame_id: "r".into() }
    }

    #[test]
    fn twist_with_covariance_stamped_is_byte_exact() {
        let mut covariance = [0.0; 36];
        covariance[0] = 0.25;
        covariance[35] = 1e6;
        let msg = TwistWithCovarianceStamped {
            header: header(),
            twist: TwistWithCovariance {
                twist: Twist {
                    linear: Vector3 { x: 1.0, y: -2.0, z: 0.0 },
                    angular: Vector3::default(),
                },
                covariance,
            },
        };
        // sec @0, nanosec @4, len 2 @8, "r\0" @12..14, pad to 16, 6 + 36 float64.
        let mut want = Bytes::default().i32(7).u32(9).string("r");
        for v in [1.0, -2.0, 0.0, 0.0, 0.0, 0.0] {
            want = want.f64(v);
        }
        for v in covariance {
            want = want.f64(v);
        }
        let want = want.done();
        assert_eq!(want.len(), 4 + 16 + 42 * 8);
        assert_eq!(&want[4 + 14..4 + 16], &[0, 0], "padding before the first float64");
        let got = encode(&msg).unwrap();
        assert_eq!(got, want);
        assert_eq!(decode::<TwistWithCovarianceStamped>(&got).unwrap(), msg);
    }

    #[test]
    fn point_cloud2_is_byte_exact() {
        let msg = PointCloud2 {
            header: header(),
            height: 1,
            width: 2,
            fields: vec![
                PointField { name: "x".into(), offset: 0, datatype: PointField::FLOAT32, count: 1 },
                PointField { name: "ab".into(), offset: 4, datatype: PointField::UINT8, count: 1 },
            ],
            is_bigendian: false,
            point_step: 5,
            row_step: 10,
            data: vec![1, 2, 3, 4, 5, 6, 7, 8, 9, 10],
            is_dense: true,
        };
        let want = Bytes::default()
            .i32(7)
            .u32(9)
            .string("r")
            .u32(1)
            .u32(2)
            .u32(2) // two fields
            .string("x")
            .u32(0)
            .u8(PointField::FLOAT32)
            .u32(1)
            .string("ab")
            .u32(4)
            .u8(PointField::UINT8)
            .u32(1)
            .u8(0) // is_bigendian
            .u32(5)
            .u32(10)
            .u32(10)
            .raw(&[1, 2, 3, 4, 5, 6, 7, 8, 9, 10])
            .u8(1) // is_dense
            .done();
        let got = encode(&msg).unwrap();
        assert_eq!(got, want);
        assert_eq!(decode::<PointCloud2>(&got).unwrap(), msg);
    }

    #[test]
    fn diagnostic_array_is_byte_exact() {
        let msg = DiagnosticArray {
            header: header(),
            status: vec![DiagnosticStatus {
                level: DiagnosticStatus::WARN,
                name: "n".into(),
                message: "m".into(),
                hardware_id: String::new(),
                values: vec![KeyValue { key: "k".into(), value: "42".into() }],
            }],
        };
        let want = Bytes::default()
            .i32(7)
            .u32(9)
            .string("r")
            .u32(1) // one status
            .u8(1)
            .string("n")
            .string("m")
            .string("")
            .u32(1) // one value
            .string("k")
            .string("42")
            .done();
        let got = encode(&msg).unwrap();
        assert_eq!(got, want);
        assert_eq!(decode::<DiagnosticArray>(&got).unwrap(), msg);
    }

    #[test]
    fn decode_names_a_wrong_header() {
        let err = decode::<Time>(&[0x00, 0x00, 0x00, 0x00, 1, 0, 0, 0, 2, 0, 0, 0]).unwrap_err();
        assert!(err.to_string().contains("00 01 00 00"), "{err}");
    }
}
