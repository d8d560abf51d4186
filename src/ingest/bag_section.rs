//! A session file's `[joints]` / `[tracker]` section that names a bag topic, as the bag
//! reader ([`super::bag`]) and the row reader see it: the topic to read and what to take
//! from its messages ([`joint_spec`], [`tracker_spec`]), the section with the messages'
//! synthetic columns ([`joint_view`], [`tracker_view`]), and the section checks of a bag.

use super::bag::rows::{self, BagSpec, Want};
use super::config::{JointLogConfig, Sensor, TrackerLogConfig};
use super::units::{QuatOrder, TimeUnit};
use std::borrow::Cow;

/// The bag topic a `[joints]` section reads, if it names one.
pub fn joint_spec(cfg: &JointLogConfig) -> Option<BagSpec> {
    Some(BagSpec {
        topic: cfg.topic.clone()?,
        msg_type: cfg.msg_type.clone(),
        stamp: cfg.stamp.unwrap_or_default(),
        frame_id: None,
        child_frame_id: None,
        want: Want::Joints(cfg.columns.clone()),
    })
}

/// The bag topic a `[tracker]` section reads, if it names one.
pub fn tracker_spec(cfg: &TrackerLogConfig) -> Option<BagSpec> {
    Some(BagSpec {
        topic: cfg.topic.clone()?,
        msg_type: cfg.msg_type.clone(),
        stamp: cfg.stamp.unwrap_or_default(),
        frame_id: cfg.frame_id.clone(),
        child_frame_id: cfg.child_frame_id.clone(),
        want: match cfg.format {
            Sensor::Smr1 => Want::Point,
            _ => Want::Pose,
        },
    })
}

/// A joint section as the row reader sees it: for a bag, the time column is the stamp's
/// (ns); a CSV section unchanged.
pub fn joint_view(cfg: &JointLogConfig) -> Cow<'_, JointLogConfig> {
    match &cfg.topic {
        None => Cow::Borrowed(cfg),
        Some(_) => {
            let mut c = cfg.clone();
            c.time_column = cfg.stamp.unwrap_or_default().column().to_string();
            c.time_unit = TimeUnit::Ns;
            Cow::Owned(c)
        }
    }
}

/// A tracker section as the row reader sees it: for a bag, the synthetic columns of the
/// message (position, quaternion w x y z; or the point) and no status column.
pub fn tracker_view(cfg: &TrackerLogConfig) -> Cow<'_, TrackerLogConfig> {
    match &cfg.topic {
        None => Cow::Borrowed(cfg),
        Some(_) => {
            let mut c = cfg.clone();
            c.time_column = cfg.stamp.unwrap_or_default().column().to_string();
            c.time_unit = TimeUnit::Ns;
            let s = |v: &[&str]| v.iter().map(|x| x.to_string()).collect::<Vec<_>>();
            match cfg.format {
                Sensor::Smr1 => c.position = s(&rows::POINT_COLUMNS),
                _ => {
                    c.position = s(&rows::POSE_COLUMNS[..3]);
                    c.quaternion = s(&rows::POSE_COLUMNS[3..]);
                    c.quaternion_order = QuatOrder::Wxyz;
                }
            }
            c.status_column = None;
            c.ok_status.clear();
            Cow::Owned(c)
        }
    }
}

/// The section checks of a bag section (instead of the CSV column checks): a format the
/// message types can carry, frames for TF.
pub fn check_tracker_section(t: &TrackerLogConfig) -> Result<(), String> {
    if t.topic.is_some() && !matches!(t.format, Sensor::Tmac | Sensor::Smr1) {
        return Err(format!(
            "[tracker] format = \"{:?}\" with a bag topic: a bag gives format = \"tmac\" (PoseStamped, TransformStamped, TFMessage) or \"smr1\" (PointStamped)",
            t.format
        )
        .to_lowercase());
    }
    Ok(())
}
