//! The node's DDS side: a ros2-client Context confined to loopback when the ROS environment asks for it,
//! a Node with its spinner on tokio, and typed publishers/subscriptions on resolved, remapped names.

use std::net::Ipv4Addr;

use anyhow::{bail, Context as _};
use plantstereo_msgs::RosMessage;
use ros2_client::{
    dds::rustdds::{self, DomainParticipantBuilder},
    Context, MessageTypeName, Name, NodeName, NodeOptions, Publisher, QosProfile, Subscription,
};

use crate::args::RosArgs;
use crate::names::NameResolver;
use crate::params::Parameters;
use crate::raw::{RawCdr, RawCdrAdapter, RawReader, RawWriter};

/// Socket receive buffer requested for DDS: room for a few full-size Mech-Mind depth images.
pub const RECEIVE_BUFFER_BYTES: usize = 32 * 1024 * 1024;

/// DDS settings read from the ROS 2 environment variables.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct DdsEnvironment {
    /// `ROS_DOMAIN_ID` (default 0).
    pub domain_id: u16,
    /// `ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST|OFF` (Jazzy) or `ROS_LOCALHOST_ONLY=1` (Humble).
    pub localhost_only: bool,
    /// How user data goes on the wire (`PLANTSTEREO_DDS_PACING`): RustDDS's default (64 KB
    /// datagrams, 128 KiB bursts, 512 MiB/s; see vendor/README.md), `MBPS,BURST_KIB[,MAX_DATAGRAM]`,
    /// or `off`.
    pub pacing: Option<rustdds::Pacing>,
}

/// What `PLANTSTEREO_DDS_PACING` holds: `off`, or `MBPS,BURST_KIB[,MAX_DATAGRAM]` (megabytes per
/// second of 10⁶ bytes, burst in KiB, largest datagram in bytes where IP may fragment, 0 for path-MTU
/// datagrams only; default 65000). The burst should stay below the smallest reader's socket buffer
/// (212992 bytes on a stock Linux host).
fn parse_pacing(text: &str) -> anyhow::Result<Option<rustdds::Pacing>> {
    let text = text.trim();
    if text.eq_ignore_ascii_case("off") {
        return Ok(None);
    }
    let bad = || {
        anyhow::anyhow!(
            "PLANTSTEREO_DDS_PACING='{text}' is invalid: expected 'off' or 'MBPS,BURST_KIB[,MAX_DATAGRAM]' \
             (e.g. '500,128' or '500,128,0')"
        )
    };
    let fields: Vec<&str> = text.split(',').map(str::trim).collect();
    let (rate, burst, datagram) = match fields[..] {
        [rate, burst] => (rate, burst, None),
        [rate, burst, datagram] => (rate, burst, Some(datagram)),
        _ => return Err(bad()),
    };
    let rate: f64 = rate.parse().map_err(|_| bad())?;
    let burst: usize = burst.parse().map_err(|_| bad())?;
    let datagram: usize = match datagram {
        None => rustdds::Pacing::DEFAULT.max_datagram_bytes,
        Some(d) => d.parse().map_err(|_| bad())?,
    };
    if !(rate.is_finite() && rate >= 0.1 && (1..=65536).contains(&burst) && datagram <= 65_000) {
        bail!(
            "{}: the rate must be at least 0.1 MB/s, the burst 1..=65536 KiB and the datagram at most 65000 bytes",
            bad()
        );
    }
    Ok(Some(rustdds::Pacing {
        bytes_per_second: (rate * 1e6) as u64,
        burst_bytes: burst * 1024,
        max_datagram_bytes: datagram,
    }))
}

impl DdsEnvironment {
    pub fn from_env() -> anyhow::Result<Self> {
        Self::from_lookup(|k| std::env::var(k).ok())
    }

    /// Reads the variables through `lookup` (testable without touching the process environment).
    pub fn from_lookup(lookup: impl Fn(&str) -> Option<String>) -> anyhow::Result<Self> {
        let domain_id = match lookup("ROS_DOMAIN_ID").filter(|v| !v.trim().is_empty()) {
            None => 0,
            Some(v) => match v.trim().parse::<u16>() {
                Ok(id) if id <= 232 => id,
                _ => bail!("ROS_DOMAIN_ID='{v}' is invalid: expected an integer 0..=232"),
            },
        };
        let range = lookup("ROS_AUTOMATIC_DISCOVERY_RANGE").unwrap_or_default();
        let localhost_only = match range.trim().to_ascii_uppercase().as_str() {
            "LOCALHOST" | "OFF" => true,
            "SUBNET" | "SYSTEM_DEFAULT" => false,
            "" => lookup("ROS_LOCALHOST_ONLY").is_some_and(|v| v.trim() == "1"),
            other => bail!(
                "ROS_AUTOMATIC_DISCOVERY_RANGE='{other}' is invalid: expected LOCALHOST, SUBNET, OFF or SYSTEM_DEFAULT"
            ),
        };
        let pacing = match lookup("PLANTSTEREO_DDS_PACING").filter(|v| !v.trim().is_empty()) {
            None => Some(rustdds::Pacing::DEFAULT),
            Some(v) => parse_pacing(&v)?,
        };
        Ok(DdsEnvironment {
            domain_id,
            localhost_only,
            pacing,
        })
    }

    /// A ros2-client context for these settings.
    pub fn context(&self) -> anyhow::Result<Context> {
        // Depth images are ~9 MB: a receive buffer smaller than one sample loses fragments faster than
        // DDS repairs them. The kernel caps this at net.core.rmem_max (docs/transport.md).
        let mut builder = DomainParticipantBuilder::new(self.domain_id)
            .socket_receive_buffer_size(RECEIVE_BUFFER_BYTES)
            .pacing(self.pacing);
        if self.localhost_only {
            builder = builder.with_only_networks([Ipv4Addr::LOCALHOST]);
        }
        let participant = builder
            .build()
            .with_context(|| format!("cannot create a DDS participant in domain {}", self.domain_id))?;
        Context::from_domain_participant(participant).context("cannot create the ROS 2 context")
    }
}

/// A running ROS 2 node: DDS context, node, name resolution and parameters. Create inside tokio.
pub struct RosNode {
    node: ros2_client::Node,
    node_name: NodeName,
    pub resolver: NameResolver,
    pub params: Parameters,
    context: Context,
}

impl RosNode {
    /// Starts node `default_name` (overridable by `-r __node:=`, `__ns:=`), spins it on tokio.
    pub fn new(default_name: &str, ros: &RosArgs) -> anyhow::Result<Self> {
        let env = DdsEnvironment::from_env()?;
        let name = ros.node_name.as_deref().unwrap_or(default_name);
        let namespace = ros.namespace.as_deref().unwrap_or("/");
        let resolver = NameResolver::new(namespace, name, ros.remaps.clone());
        let params = Parameters::resolve(&resolver.node_fqn(), ros)?;
        let context = env.context()?;
        let node_name = NodeName::new(&resolver.namespace, name)
            .map_err(|e| anyhow::anyhow!("node name '{}': {e:?}", resolver.node_fqn()))?;
        let mut node = context
            .new_node(node_name.clone(), NodeOptions::new().enable_rosout(false))
            .map_err(|e| anyhow::anyhow!("cannot create node '{}': {e:?}", resolver.node_fqn()))?;
        let spinner = node
            .spinner()
            .map_err(|e| anyhow::anyhow!("node spinner: {e:?}"))?;
        tokio::spawn(async move {
            if let Err(e) = spinner.spin().await {
                tracing::error!("node spinner stopped: {e:?}");
            }
        });
        tracing::info!(
            node = %resolver.node_fqn(),
            domain = env.domain_id,
            localhost_only = env.localhost_only,
            "node started"
        );
        Ok(RosNode {
            node,
            node_name,
            resolver,
            params,
            context,
        })
    }

    fn topic<M: RosMessage>(&self, name: &str, qos: &QosProfile) -> anyhow::Result<(String, rustdds::Topic)> {
        self.topic_of_type(name, M::DEF.type_name, qos)
    }

    /// Creates the DDS topic of `name` (resolved and remapped) for ROS type `type_name` (`pkg/msg/Type`).
    fn topic_of_type(
        &self,
        name: &str,
        type_name: &str,
        qos: &QosProfile,
    ) -> anyhow::Result<(String, rustdds::Topic)> {
        let resolved = self.resolver.resolve(name)?;
        let ros_name = Name::parse(&resolved).map_err(|e| anyhow::anyhow!("topic '{resolved}': {e:?}"))?;
        let (package, type_base) = match type_name.split('/').collect::<Vec<_>>()[..] {
            [package, "msg", base] | [package, base] => (package, base),
            _ => bail!("message type '{type_name}' is malformed: expected pkg/msg/Type"),
        };
        // Created on the participant (not through ros2-client) so that the topic carries resource limits:
        // see `bounded_policies`.
        let topic = self
            .context
            .domain_participant()
            .create_topic(
                ros_name.to_dds_name("rt", &self.node_name, ""),
                MessageTypeName::new(package, type_base).dds_msg_type(),
                &bounded_policies(qos),
                rustdds::TopicKind::NoKey,
            )
            .map_err(|e| anyhow::anyhow!("cannot create topic '{resolved}' of type {type_name}: {e:?}"))?;
        Ok((resolved, topic))
    }

    /// A reader of serialized payloads of any type (the bag recorder's).
    pub fn raw_reader(
        &self,
        name: &str,
        type_name: &str,
        qos: QosProfile,
    ) -> anyhow::Result<(String, RawReader)> {
        let (resolved, topic) = self.topic_of_type(name, type_name, &qos)?;
        let policies: rustdds::QosPolicies = (&qos).into();
        let reader = self
            .context
            .domain_participant()
            .create_subscriber(&policies)
            .and_then(|s| s.create_simple_datareader_no_key::<RawCdr, RawCdrAdapter>(&topic, Some(policies)))
            .map_err(|e| anyhow::anyhow!("cannot subscribe to '{resolved}': {e:?}"))?;
        Ok((resolved, reader))
    }

    /// A writer of serialized payloads of any type (the bag player's).
    pub fn raw_writer(
        &self,
        name: &str,
        type_name: &str,
        qos: QosProfile,
    ) -> anyhow::Result<(String, RawWriter)> {
        let (resolved, topic) = self.topic_of_type(name, type_name, &qos)?;
        let policies: rustdds::QosPolicies = (&qos).into();
        let writer = self
            .context
            .domain_participant()
            .create_publisher(&policies)
            .and_then(|p| p.create_datawriter_no_key::<RawCdr, RawCdrAdapter>(&topic, Some(policies)))
            .map_err(|e| anyhow::anyhow!("cannot publish on '{resolved}': {e:?}"))?;
        Ok((resolved, writer))
    }

    /// Subscribes to `name` (resolved and remapped) with `qos`.
    pub fn subscribe<M: RosMessage>(
        &mut self,
        name: &str,
        qos: QosProfile,
    ) -> anyhow::Result<Subscription<M>> {
        let (resolved, topic) = self.topic::<M>(name, &qos)?;
        let sub = self
            .node
            .create_subscription::<M>(&topic, Some(qos))
            .map_err(|e| anyhow::anyhow!("cannot subscribe to '{resolved}': {e:?}"))?;
        tracing::debug!(topic = %resolved, r#type = M::DEF.type_name, "subscribed");
        Ok(sub)
    }

    /// Waits until `name` has a publisher, then subscribes with the QoS that matches all its publishers
    /// best: reliable when every one is reliable (large messages such as depth images then arrive whole
    /// rather than lost to a dropped fragment), best effort otherwise; keep last `depth`.
    pub async fn subscribe_matching<M: RosMessage>(
        &mut self,
        name: &str,
        depth: usize,
    ) -> anyhow::Result<Subscription<M>> {
        let mut waited = 0u32;
        let writers = loop {
            let writers = self.offered_qos(name)?;
            if !writers.is_empty() {
                break writers;
            }
            if waited.is_multiple_of(50) {
                tracing::info!(topic = %self.resolve(name)?, "waiting for a publisher");
            }
            waited += 1;
            tokio::time::sleep(std::time::Duration::from_millis(100)).await;
        };
        let qos = matching_qos(&writers, depth);
        let reliable = matches!(qos.reliability, ros2_client::qos::Reliability::Reliable { .. });
        tracing::info!(topic = %self.resolve(name)?, reliable, "subscribing");
        self.subscribe(name, qos)
    }

    /// Two readers of a topic that may be latched or streamed (camera_info): best-effort volatile matches
    /// every publisher, reliable transient-local also gets a latched sample published before we started.
    pub fn subscribe_streamed_or_latched<M: RosMessage>(
        &mut self,
        name: &str,
    ) -> anyhow::Result<[Subscription<M>; 2]> {
        Ok([
            self.subscribe(name, crate::qos::sensor_data())?,
            self.subscribe(name, crate::qos::latched())?,
        ])
    }

    /// Advertises `name` (resolved and remapped) with `qos`.
    pub fn publisher<M: RosMessage>(&mut self, name: &str, qos: QosProfile) -> anyhow::Result<Publisher<M>> {
        let (resolved, topic) = self.topic::<M>(name, &qos)?;
        let publisher = self
            .node
            .create_publisher::<M>(&topic, Some(qos))
            .map_err(|e| anyhow::anyhow!("cannot publish on '{resolved}': {e:?}"))?;
        tracing::debug!(topic = %resolved, r#type = M::DEF.type_name, "advertised");
        Ok(publisher)
    }

    /// Advertises one of our own topics with the type and QoS that `topics::PUBLISHED` gives it (what
    /// docs/topics.md tells subscribers); an error when it is not there or `M` is not its type.
    pub fn advertise<M: RosMessage>(&mut self, name: &'static str) -> anyhow::Result<Publisher<M>> {
        let spec = crate::topics::published(name)
            .ok_or_else(|| anyhow::anyhow!("{name}: not one of our topics (runtime::topics::PUBLISHED)"))?;
        anyhow::ensure!(
            spec.type_name == M::DEF.type_name,
            "{name} carries {} (runtime::topics::PUBLISHED), not {}",
            spec.type_name,
            M::DEF.type_name
        );
        self.publisher(name, spec.qos.profile())
    }

    /// The resolved name of `name` for this node.
    pub fn resolve(&self, name: &str) -> anyhow::Result<String> {
        Ok(self.resolver.resolve(name)?)
    }

    /// Topics seen on the DDS graph: (ROS name, ROS type name), e.g. `/chatter`, `std_msgs/msg/String`.
    pub fn discovered_topics(&self) -> Vec<(String, String)> {
        self.context
            .discovered_topics()
            .into_iter()
            .map(|t| (ros_topic_name(&t.name), ros_type_name(&t.type_name)))
            .collect()
    }

    /// The QoS the discovered writers of `topic` (a ROS name, resolved and remapped) offer.
    pub fn offered_qos(&self, topic: &str) -> anyhow::Result<Vec<OfferedQos>> {
        let dds_name = format!("rt{}", self.resolver.resolve(topic)?);
        Ok(self
            .context
            .domain_participant()
            .discovered_writers()
            .into_iter()
            .filter(|w| w.publication_topic_data.topic_name == dds_name)
            .map(|w| {
                let data = &w.publication_topic_data;
                OfferedQos {
                    reliable: matches!(
                        data.reliability,
                        Some(rustdds::policy::Reliability::Reliable { .. })
                    ),
                    transient_local: matches!(
                        data.durability,
                        Some(rustdds::policy::Durability::TransientLocal)
                            | Some(rustdds::policy::Durability::Transient)
                            | Some(rustdds::policy::Durability::Persistent)
                    ),
                }
            })
            .collect())
    }

    /// The underlying ros2-client node (graph queries, waiting for matches).
    pub fn inner(&self) -> &ros2_client::Node {
        &self.node
    }
}

/// The DDS policies of `qos` with resource limits equal to its history depth.
///
/// Why: RustDDS keeps every received sample of a topic in the participant's topic cache until the
/// topic's `ResourceLimits::max_samples` is exceeded, whatever the readers' history depth, and takes 64
/// when the topic has none — which ros2-client's QoS profiles never set. For a 9 MB depth image that is
/// 590 MB held per topic: the registration node grew ~8 MB/s until it reached it. A topic created with
/// `max_samples` = depth keeps `depth` samples, as the history QoS means (RustDDS 0.15
/// `TopicCache::update_keep_limits` / `remove_changes_before`; readers inherit the topic's limits through
/// `QosPolicies::modify_by`). Reproduced by `tests/soak.rs`.
pub fn bounded_policies(qos: &QosProfile) -> rustdds::QosPolicies {
    let base: rustdds::QosPolicies = qos.into();
    let depth = match qos.history {
        ros2_client::qos::History::KeepLast { depth } => depth.max(1) as i32,
        ros2_client::qos::History::KeepAll => KEEP_ALL_SAMPLES,
    };
    let limits = rustdds::QosPolicyBuilder::new()
        .resource_limits(rustdds::policy::ResourceLimits {
            max_samples: depth,
            max_instances: 1,
            max_samples_per_instance: depth,
        })
        .build();
    base.modify_by(&limits)
}

/// Samples a keep-all topic may hold (RustDDS' own default limit).
const KEEP_ALL_SAMPLES: i32 = 64;

/// Publishing with errors that name the message type (ros2-client's carry the whole message back).
pub trait Publish<M> {
    fn send(&self, msg: M) -> anyhow::Result<()>;
}

impl<M: RosMessage> Publish<M> for Publisher<M> {
    fn send(&self, msg: M) -> anyhow::Result<()> {
        self.publish(msg)
            .map_err(|e| anyhow::anyhow!("cannot publish a {}: {e}", M::DEF.type_name))
    }
}

/// The subscription QoS that matches every one of `writers` best, keep last `depth`: reliable when all
/// are reliable (large messages then arrive whole rather than lost to a dropped fragment), else best
/// effort, which matches any writer.
pub fn matching_qos(writers: &[OfferedQos], depth: usize) -> QosProfile {
    if !writers.is_empty() && writers.iter().all(|w| w.reliable) {
        crate::qos::reliable(depth)
    } else {
        crate::qos::sensor_data().history(ros2_client::qos::History::KeepLast { depth })
    }
}

/// What one discovered writer offers (DDS discovery carries reliability and durability, not history).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct OfferedQos {
    pub reliable: bool,
    pub transient_local: bool,
}

/// `rt/zed/left/image` → `/zed/left/image`; other DDS names are kept as they are.
pub fn ros_topic_name(dds_name: &str) -> String {
    dds_name
        .strip_prefix("rt")
        .map(str::to_owned)
        .unwrap_or_else(|| dds_name.to_owned())
}

/// `sensor_msgs::msg::dds_::Image_` → `sensor_msgs/msg/Image`; other names are kept as they are.
pub fn ros_type_name(dds_type: &str) -> String {
    match dds_type.split_once("::msg::dds_::") {
        Some((pkg, name)) => format!("{pkg}/msg/{}", name.trim_end_matches('_')),
        None => dds_type.to_owned(),
    }
}

/// The readers of [`RosNode::subscribe_streamed_or_latched`] as one stream: whichever delivers.
pub fn merged<M: 'static + serde::de::DeserializeOwned + Send + Sync>(
    readers: &[Subscription<M>],
) -> futures::stream::SelectAll<
    futures::stream::BoxStream<'_, ros2_client::ReadResult<(M, ros2_client::MessageInfo)>>,
> {
    use futures::StreamExt as _;
    futures::stream::select_all(readers.iter().map(|r| r.async_stream().boxed()))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn dds_names_to_ros_names() {
        assert_eq!(
            ros_topic_name("rt/zed/zed_node/left/image_rect_color"),
            "/zed/zed_node/left/image_rect_color"
        );
        assert_eq!(ros_topic_name("DCPSParticipant"), "DCPSParticipant");
        assert_eq!(
            ros_type_name("sensor_msgs::msg::dds_::Image_"),
            "sensor_msgs/msg/Image"
        );
        assert_eq!(ros_type_name("Foo"), "Foo");
    }

    fn env(vars: &[(&str, &str)]) -> anyhow::Result<DdsEnvironment> {
        let vars: Vec<(String, String)> = vars.iter().map(|(k, v)| (k.to_string(), v.to_string())).collect();
        DdsEnvironment::from_lookup(|k| vars.iter().find(|(n, _)| n == k).map(|(_, v)| v.clone()))
    }

    #[test]
    fn ros_environment_variables() {
        assert_eq!(
            env(&[]).unwrap(),
            DdsEnvironment {
                domain_id: 0,
                localhost_only: false,
                pacing: Some(rustdds::Pacing::DEFAULT),
            }
        );
        let e = env(&[
            ("ROS_DOMAIN_ID", "42"),
            ("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST"),
        ])
        .unwrap();
        assert_eq!(
            e,
            DdsEnvironment {
                domain_id: 42,
                localhost_only: true,
                pacing: Some(rustdds::Pacing::DEFAULT),
            }
        );
        assert!(env(&[("ROS_LOCALHOST_ONLY", "1")]).unwrap().localhost_only);
        assert!(!env(&[("ROS_LOCALHOST_ONLY", "0")]).unwrap().localhost_only);
        assert!(
            !env(&[
                ("ROS_AUTOMATIC_DISCOVERY_RANGE", "SUBNET"),
                ("ROS_LOCALHOST_ONLY", "1")
            ])
            .unwrap()
            .localhost_only
        );
        let err = env(&[("ROS_DOMAIN_ID", "300")]).unwrap_err().to_string();
        assert!(err.contains("ROS_DOMAIN_ID='300'"), "{err}");
        assert!(env(&[("ROS_AUTOMATIC_DISCOVERY_RANGE", "LAN")]).is_err());
    }

    #[test]
    fn pacing_from_the_environment() {
        assert_eq!(env(&[("PLANTSTEREO_DDS_PACING", "off")]).unwrap().pacing, None);
        assert_eq!(
            env(&[("PLANTSTEREO_DDS_PACING", " 50 , 64 ")]).unwrap().pacing,
            Some(rustdds::Pacing {
                bytes_per_second: 50_000_000,
                burst_bytes: 65536,
                max_datagram_bytes: 65_000,
            })
        );
        assert_eq!(
            env(&[("PLANTSTEREO_DDS_PACING", "50,64,0")])
                .unwrap()
                .pacing
                .unwrap()
                .max_datagram_bytes,
            0
        );
        for bad in [
            "fast",
            "50",
            "50,0",
            "0,64",
            "nan,64",
            "50,x",
            "50,64,70000",
            "1,2,3,4",
        ] {
            let err = env(&[("PLANTSTEREO_DDS_PACING", bad)]).unwrap_err().to_string();
            assert!(
                err.contains("PLANTSTEREO_DDS_PACING") && err.contains("MBPS,BURST_KIB"),
                "{bad}: {err}"
            );
        }
    }
}
