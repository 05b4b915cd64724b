//! CDR (little-endian, XCDR1) encoding with the 4-byte encapsulation header, as ROS 2 puts on the wire
//! and in bags. Uses `cdr-encoding`, the serializer rustdds (and so ros2-client) uses.

use byteorder::LittleEndian;
use serde::{de::DeserializeOwned, Serialize};

/// Encapsulation header of plain little-endian CDR (`CDR_LE`, options 0).
pub const CDR_LE_HEADER: [u8; 4] = [0x00, 0x01, 0x00, 0x00];

/// Why a CDR payload could not be encoded or decoded.
#[derive(Debug, thiserror::Error)]
pub enum CdrError {
    #[error("CDR payload is {0} bytes, shorter than the 4-byte encapsulation header")]
    TooShort(usize),
    #[error("unsupported CDR encapsulation {0:02x?}: expected little-endian plain CDR (00 01); big-endian (00 00) and XCDR2 (00 06..00 0b) are not supported")]
    UnsupportedEncapsulation([u8; 2]),
    #[error("CDR body does not decode as {type_name}: {source}")]
    Decode {
        type_name: &'static str,
        source: cdr_encoding::Error,
    },
    #[error("{type_name}: {trailing} bytes left after the message (at most 3 padding bytes are allowed)")]
    TrailingBytes {
        type_name: &'static str,
        trailing: usize,
    },
    #[error("cannot encode {type_name} as CDR: {source}")]
    Encode {
        type_name: &'static str,
        source: cdr_encoding::Error,
    },
}

/// Encodes a message body and prepends the `CDR_LE` encapsulation header.
pub fn encode<M: crate::RosMessage>(msg: &M) -> Result<Vec<u8>, CdrError> {
    encode_any(msg, M::DEF.type_name)
}

/// Decodes a payload that starts with an encapsulation header.
pub fn decode<M: crate::RosMessage>(payload: &[u8]) -> Result<M, CdrError> {
    decode_any(payload, M::DEF.type_name)
}

/// [`encode`] for any serde type (test message sets that have no [`crate::RosMessage`] impl).
pub fn encode_any<T: Serialize>(msg: &T, type_name: &'static str) -> Result<Vec<u8>, CdrError> {
    let mut out = Vec::with_capacity(256);
    out.extend_from_slice(&CDR_LE_HEADER);
    cdr_encoding::to_writer::<T, LittleEndian, _>(&mut out, msg)
        .map_err(|source| CdrError::Encode { type_name, source })?;
    Ok(out)
}

/// [`decode`] for any serde type. Alignment counts from after the header; up to 3 padding bytes may follow.
pub fn decode_any<T: DeserializeOwned>(payload: &[u8], type_name: &'static str) -> Result<T, CdrError> {
    let body = body(payload)?;
    let (msg, used) = cdr_encoding::from_bytes::<T, LittleEndian>(body)
        .map_err(|source| CdrError::Decode { type_name, source })?;
    let trailing = body.len() - used;
    if trailing > 3 {
        return Err(CdrError::TrailingBytes { type_name, trailing });
    }
    Ok(msg)
}

/// Checks the encapsulation header and returns the CDR body after it.
pub fn body(payload: &[u8]) -> Result<&[u8], CdrError> {
    if payload.len() < 4 {
        return Err(CdrError::TooShort(payload.len()));
    }
    let kind = [payload[0], payload[1]];
    if kind != [0x00, 0x01] {
        return Err(CdrError::UnsupportedEncapsulation(kind));
    }
    Ok(&payload[4..])
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::std_msgs::Header;

    #[test]
    fn header_is_prepended_and_checked() {
        let h = Header::new(crate::builtin_interfaces::Time { sec: 1, nanosec: 2 }, "cam");
        let bytes = encode(&h).unwrap();
        assert_eq!(&bytes[..4], &CDR_LE_HEADER);
        assert_eq!(decode::<Header>(&bytes).unwrap(), h);

        let mut big_endian = bytes.clone();
        big_endian[1] = 0x00;
        let err = decode::<Header>(&big_endian).unwrap_err();
        assert!(err.to_string().contains("big-endian"), "{err}");

        let mut xcdr2 = bytes.clone();
        xcdr2[1] = 0x07;
        assert!(matches!(
            decode::<Header>(&xcdr2),
            Err(CdrError::UnsupportedEncapsulation([0, 7]))
        ));
        assert!(matches!(
            decode::<Header>(&bytes[..2]),
            Err(CdrError::TooShort(2))
        ));
    }

    #[test]
    fn truncated_and_padded_payloads() {
        let h = Header::new(
            crate::builtin_interfaces::Time { sec: 1, nanosec: 2 },
            "camera_frame",
        );
        let bytes = encode(&h).unwrap();
        let err = decode::<Header>(&bytes[..bytes.len() - 3]).unwrap_err();
        assert!(err.to_string().contains("std_msgs/msg/Header"), "{err}");
        let mut padded = bytes.clone();
        padded.extend_from_slice(&[0, 0, 0]);
        assert_eq!(decode::<Header>(&padded).unwrap(), h);
        padded.push(0);
        assert!(matches!(
            decode::<Header>(&padded),
            Err(CdrError::TrailingBytes { trailing: 4, .. })
        ));
    }
}
