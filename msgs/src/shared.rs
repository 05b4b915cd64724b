//! [`Shared`]: a message published without copying it.
//!
//! A publisher takes its message by value and only reads it to serialize. Keeping a big message (a
//! cloud also written to PLY, a frame published again) and publishing a clone copies every byte first;
//! `Shared<M>` is an `Arc<M>` with `M`'s wire form and type, so a clone costs a reference count.

use std::sync::Arc;

use serde::{Deserialize, Deserializer, Serialize, Serializer};

use crate::{MsgDef, RosMessage};

/// `M` behind an [`Arc`]: serialized and typed exactly as `M` (same CDR bytes, same ROS type).
#[derive(Debug, PartialEq)]
pub struct Shared<M>(pub Arc<M>);

impl<M> Shared<M> {
    pub fn new(message: M) -> Self {
        Shared(Arc::new(message))
    }
}

impl<M> Clone for Shared<M> {
    fn clone(&self) -> Self {
        Shared(Arc::clone(&self.0))
    }
}

impl<M> std::ops::Deref for Shared<M> {
    type Target = M;
    fn deref(&self) -> &M {
        &self.0
    }
}

impl<M: Serialize> Serialize for Shared<M> {
    fn serialize<S: Serializer>(&self, serializer: S) -> Result<S::Ok, S::Error> {
        self.0.serialize(serializer)
    }
}

impl<'de, M: Deserialize<'de>> Deserialize<'de> for Shared<M> {
    fn deserialize<D: Deserializer<'de>>(deserializer: D) -> Result<Self, D::Error> {
        M::deserialize(deserializer).map(Shared::new)
    }
}

impl<M: RosMessage + Sync> RosMessage for Shared<M> {
    const DEF: &'static MsgDef = M::DEF;
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sensor_msgs::Image;

    #[test]
    fn same_bytes_and_type_as_the_message_and_clones_share_it() {
        let image = Image {
            height: 2,
            width: 3,
            encoding: "mono8".into(),
            step: 3,
            data: (0..6).collect(),
            ..Default::default()
        };
        let shared = Shared::new(image.clone());
        let bytes = crate::encode(&shared).unwrap();
        assert_eq!(bytes, crate::encode(&image).unwrap());
        assert_eq!(
            <Shared<Image> as RosMessage>::DEF.type_name,
            "sensor_msgs/msg/Image"
        );
        let back: Shared<Image> = crate::decode(&bytes).unwrap();
        assert_eq!(*back, image);
        let other = shared.clone();
        assert!(Arc::ptr_eq(&shared.0, &other.0));
        assert_eq!(Arc::strong_count(&shared.0), 2);
    }
}
