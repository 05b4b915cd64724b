//! Type-agnostic DDS endpoints that move serialized CDR payloads as they are, for the bag recorder and
//! player: no decode on receive, no re-encode on send, any message type by name.

use std::convert::Infallible;

use ros2_client::dds::rustdds::{
    self,
    no_key::{Decode, DefaultDecoder, DeserializerAdapter, SerializerAdapter},
    RepresentationIdentifier,
};

/// One serialized message: the 4-byte encapsulation header followed by the CDR body, as stored in bags.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct RawCdr {
    pub payload: Vec<u8>,
}

/// Why a payload cannot be sent as it is.
#[derive(Debug, thiserror::Error)]
#[error("payload of {len} bytes with encapsulation {header:02x?} cannot be sent: expected little-endian plain CDR (00 01 ..)")]
pub struct RawPayloadError {
    pub header: [u8; 2],
    pub len: usize,
}

/// The rustdds adapter for [`RawCdr`].
pub struct RawCdrAdapter;

/// Copies the received bytes, re-attaching the encapsulation header rustdds has split off.
#[derive(Debug, Clone, Copy)]
pub struct RawCdrDecoder;

impl<'de> Decode<'de, RawCdr> for RawCdrDecoder {
    type Error = Infallible;

    fn decode_bytes(
        self,
        input: &'de [u8],
        encoding: RepresentationIdentifier,
    ) -> Result<RawCdr, Infallible> {
        let mut payload = Vec::with_capacity(input.len() + 4);
        payload.extend_from_slice(&encoding.to_bytes());
        payload.extend_from_slice(&[0, 0]);
        payload.extend_from_slice(input);
        Ok(RawCdr { payload })
    }
}

impl DeserializerAdapter<RawCdr> for RawCdrAdapter {
    type Error = Infallible;
    type Decoded = RawCdr;

    fn supported_encodings() -> &'static [RepresentationIdentifier] {
        &[RepresentationIdentifier::CDR_LE, RepresentationIdentifier::CDR_BE]
    }

    fn transform_decoded(decoded: RawCdr) -> RawCdr {
        decoded
    }
}

impl DefaultDecoder<RawCdr> for RawCdrAdapter {
    type Decoder = RawCdrDecoder;
    const DECODER: RawCdrDecoder = RawCdrDecoder;
}

impl SerializerAdapter<RawCdr> for RawCdrAdapter {
    type Error = RawPayloadError;

    fn output_encoding() -> RepresentationIdentifier {
        RepresentationIdentifier::CDR_LE
    }

    fn to_bytes(value: &RawCdr) -> Result<bytes::Bytes, RawPayloadError> {
        let p = &value.payload;
        if p.len() < 4 || p[..2] != [0x00, 0x01] {
            let header = [p.first().copied().unwrap_or(0), p.get(1).copied().unwrap_or(0)];
            return Err(RawPayloadError { header, len: p.len() });
        }
        Ok(bytes::Bytes::copy_from_slice(&p[4..]))
    }
}

/// A writer of serialized payloads.
pub type RawWriter = rustdds::no_key::DataWriter<RawCdr, RawCdrAdapter>;
/// A reader of serialized payloads.
pub type RawReader = rustdds::no_key::SimpleDataReader<RawCdr, RawCdrAdapter>;

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn payload_keeps_its_header_both_ways() {
        let got = RawCdrDecoder
            .decode_bytes(&[1, 2, 3], RepresentationIdentifier::CDR_LE)
            .unwrap();
        assert_eq!(got.payload, [0, 1, 0, 0, 1, 2, 3]);
        assert_eq!(&RawCdrAdapter::to_bytes(&got).unwrap()[..], &[1, 2, 3]);
        let big_endian = RawCdr {
            payload: vec![0, 0, 0, 0, 9],
        };
        let err = RawCdrAdapter::to_bytes(&big_endian).unwrap_err();
        assert!(err.to_string().contains("little-endian"), "{err}");
        assert!(RawCdrAdapter::to_bytes(&RawCdr { payload: vec![0] }).is_err());
    }
}
