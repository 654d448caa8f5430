//! `ros2msg` schema text, as rosbag2 (Jazzy) stores it in an MCAP schema record: the root
//! type's .msg text, then each dependency once (breadth first, in order of first use), each
//! introduced by a line of exactly 80 `=` and a line `MSG: pkg/Type` (without `/msg/`).

use std::collections::VecDeque;

/// The line between two definitions: exactly 80 `=`.
pub const SEPARATOR: &str =
    "================================================================================";

/// `std_msgs/msg/Header`, as shipped by ROS 2 Jazzy.
/// `std_msgs/msg/String` as in ros2/common_interfaces (the type of `gearbox_description`).
pub const STD_MSGS_STRING: &str = "\
# This was originally provided as an example message.
# It is deprecated as of Foxy
# It is recommended to create your own semantically meaningful message.
# However if you would like to continue using this please use the equivalent in example_msgs.

string data
";

pub const STD_MSGS_HEADER: &str = "\
# Standard metadata for higher-level stamped data types.
# This is generally used to communicate timestamped data
# in a particular coordinate frame.

# Two-integer timestamp that is expressed as seconds and nanoseconds.
builtin_interfaces/Time stamp

# Transform frame with which this data is associated.
string frame_id
";

/// `builtin_interfaces/msg/Time`, as shipped by ROS 2 Jazzy.
pub const BUILTIN_INTERFACES_TIME: &str = "\
# This message communicates ROS Time defined here:
# https://design.ros2.org/articles/clock_and_time.html

# The seconds component, valid over all int32 values.
int32 sec

# The nanoseconds component, valid in the range [0, 1e9), to be added to the seconds component.
# e.g.
# The time -1.7 seconds is represented as {sec: -2, nanosec: 3e8}
# The time 1.7 seconds is represented as {sec: 1, nanosec: 7e8}
uint32 nanosec
";

/// `diagnostic_msgs/msg/DiagnosticArray`, as in ros2/common_interfaces (the type of
/// `/diagnostics`, which the live Foxglove view shows).
pub const DIAGNOSTIC_ARRAY: &str = "\
# This message is used to send diagnostic information about the state of the robot.
std_msgs/Header header # for timestamp
DiagnosticStatus[] status # an array of components being reported on
";

/// `diagnostic_msgs/msg/DiagnosticStatus`, as in ros2/common_interfaces.
pub const DIAGNOSTIC_STATUS: &str = "\
# This message holds the status of an individual component of the robot.

# Possible levels of operations.
byte OK=0
byte WARN=1
byte ERROR=2
byte STALE=3

# Level of operation enumerated above.
byte level
# A description of the test/component reporting.
string name
# A description of the status.
string message
# A hardware unique string.
string hardware_id
# An array of values associated with the status.
KeyValue[] values

";

/// `diagnostic_msgs/msg/KeyValue`, as in ros2/common_interfaces.
pub const DIAGNOSTIC_KEY_VALUE: &str = "\
# What to label this value when viewing.
string key
# A value to track over time.
string value
";

/// `rosgraph_msgs/msg/Clock`, as in ros2/rcl_interfaces (the type of `/clock`).
pub const ROSGRAPH_CLOCK: &str = "\
# This message communicates the current time.
#
# For more information, see https://design.ros2.org/articles/clock_and_time.html.
builtin_interfaces/Time clock
";

/// Every .msg definition this crate knows: (`pkg/Type`, text).
const DEFINITIONS: &[(&str, &str)] = &[
    (
        "gearbox_msgs/AccelerationBlock",
        include_str!("../../msg/msg/AccelerationBlock.msg"),
    ),
    (
        "gearbox_msgs/TachoPulses",
        include_str!("../../msg/msg/TachoPulses.msg"),
    ),
    (
        "gearbox_msgs/GearboxState",
        include_str!("../../msg/msg/GearboxState.msg"),
    ),
    (
        "gearbox_msgs/FaultState",
        include_str!("../../msg/msg/FaultState.msg"),
    ),
    (
        "gearbox_msgs/Fault",
        include_str!("../../msg/msg/Fault.msg"),
    ),
    (
        "gearbox_msgs/FaultSize",
        include_str!("../../msg/msg/FaultSize.msg"),
    ),
    (
        "gearbox_msgs/VibrationIndicators",
        include_str!("../../msg/msg/VibrationIndicators.msg"),
    ),
    ("std_msgs/Header", STD_MSGS_HEADER),
    ("std_msgs/String", STD_MSGS_STRING),
    ("builtin_interfaces/Time", BUILTIN_INTERFACES_TIME),
    ("diagnostic_msgs/DiagnosticArray", DIAGNOSTIC_ARRAY),
    ("diagnostic_msgs/DiagnosticStatus", DIAGNOSTIC_STATUS),
    ("diagnostic_msgs/KeyValue", DIAGNOSTIC_KEY_VALUE),
    ("rosgraph_msgs/Clock", ROSGRAPH_CLOCK),
];

/// `pkg/msg/Type` or `pkg/Type` → `pkg/Type`.
fn short_name(type_name: &str) -> String {
    match type_name.split('/').collect::<Vec<_>>().as_slice() {
        [pkg, "msg", ty] => format!("{pkg}/{ty}"),
        _ => type_name.to_string(),
    }
}

/// The .msg text of a known type (`pkg/msg/Type` or `pkg/Type`).
pub fn definition(type_name: &str) -> Option<&'static str> {
    let name = short_name(type_name);
    DEFINITIONS
        .iter()
        .find(|(n, _)| *n == name)
        .map(|(_, text)| *text)
}

/// Complex field types of a .msg text, as `pkg/Type`, in order of appearance. A bare
/// `Type` refers to `own_pkg/Type`; `Header` alone is `std_msgs/Header` (ROS 1 legacy).
pub fn dependencies(own_pkg: &str, text: &str) -> Vec<String> {
    const PRIMITIVES: &[&str] = &[
        "bool", "byte", "char", "float32", "float64", "int8", "uint8", "int16", "uint16", "int32",
        "uint32", "int64", "uint64", "string", "wstring",
    ];
    let mut deps = Vec::new();
    for line in text.lines() {
        let line = line.split('#').next().unwrap_or("").trim();
        let Some(ty) = line.split_whitespace().next() else {
            continue;
        };
        // A constant (`int32 X=1`) has `=` in its name; its type is primitive anyway.
        let base = ty.split('[').next().unwrap_or(ty);
        let base = base.split("<=").next().unwrap_or(base);
        if PRIMITIVES.contains(&base) {
            continue;
        }
        let full = if base.contains('/') {
            short_name(base)
        } else if base == "Header" {
            "std_msgs/Header".to_string()
        } else {
            format!("{own_pkg}/{base}")
        };
        if !deps.contains(&full) {
            deps.push(full);
        }
    }
    deps
}

/// The `ros2msg` schema text of `type_name` (`pkg/msg/Type`), or `None` if the type or one of
/// its dependencies is unknown.
pub fn ros2msg(type_name: &str) -> Option<String> {
    let root = short_name(type_name);
    let mut text = definition(&root)?.to_string();
    let mut seen = vec![root.clone()];
    let mut queue: VecDeque<String> = VecDeque::from([root]);
    while let Some(name) = queue.pop_front() {
        let pkg = name.split('/').next().unwrap_or("");
        for dep in dependencies(pkg, definition(&name)?) {
            if seen.contains(&dep) {
                continue;
            }
            let dep_text = definition(&dep)?;
            text.push('\n');
            text.push_str(SEPARATOR);
            text.push_str("\nMSG: ");
            text.push_str(&dep);
            text.push('\n');
            text.push_str(dep_text);
            seen.push(dep.clone());
            queue.push_back(dep);
        }
    }
    Some(text)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::msgs::{AccelerationBlock, GearboxState, Header, RosMessage, TachoPulses, Time};

    /// Every type the node publishes has its schema (the live Foxglove view advertises each
    /// with it; a missing one stops the view's start).
    #[test]
    fn every_published_type_has_a_schema() {
        use crate::msgs::{Clock, DiagnosticArray, FaultState, StringMsg, VibrationIndicators};
        for ty in [
            AccelerationBlock::TYPE_NAME,
            TachoPulses::TYPE_NAME,
            GearboxState::TYPE_NAME,
            FaultState::TYPE_NAME,
            VibrationIndicators::TYPE_NAME,
            StringMsg::TYPE_NAME,
            DiagnosticArray::TYPE_NAME,
            Clock::TYPE_NAME,
        ] {
            assert!(ros2msg(ty).is_some(), "{ty}");
        }
        let d = ros2msg(DiagnosticArray::TYPE_NAME).unwrap();
        for dep in [
            "MSG: std_msgs/Header",
            "MSG: diagnostic_msgs/DiagnosticStatus",
            "MSG: diagnostic_msgs/KeyValue",
            "MSG: builtin_interfaces/Time",
        ] {
            assert_eq!(d.matches(dep).count(), 1, "{dep} in\n{d}");
        }
    }

    #[test]
    fn separator_is_80_equals() {
        assert_eq!(SEPARATOR.len(), 80);
        assert!(SEPARATOR.chars().all(|c| c == '='));
    }

    #[test]
    fn acceleration_block_schema_has_each_dependency_once() {
        let s = ros2msg(AccelerationBlock::TYPE_NAME).unwrap();
        assert!(s.starts_with(include_str!("../../msg/msg/AccelerationBlock.msg")));
        let sections: Vec<&str> = s.split(&format!("\n{SEPARATOR}\n")).collect();
        assert_eq!(sections.len(), 3);
        assert_eq!(
            sections[1],
            format!("MSG: std_msgs/Header\n{STD_MSGS_HEADER}")
        );
        assert_eq!(
            sections[2],
            format!("MSG: builtin_interfaces/Time\n{BUILTIN_INTERFACES_TIME}")
        );
        assert!(!s.contains("MSG: std_msgs/msg/"));
    }

    #[test]
    fn tacho_pulses_lists_time_once() {
        // Time is used by the root (a sequence) and by Header: written once, after Header.
        let s = ros2msg(TachoPulses::TYPE_NAME).unwrap();
        assert_eq!(s.matches("MSG: builtin_interfaces/Time\n").count(), 1);
        assert_eq!(s.matches("MSG: ").count(), 2);
        assert!(
            s.find("MSG: std_msgs/Header").unwrap()
                < s.find("MSG: builtin_interfaces/Time").unwrap()
        );
    }

    #[test]
    fn every_message_type_has_a_schema() {
        for t in [
            AccelerationBlock::TYPE_NAME,
            TachoPulses::TYPE_NAME,
            GearboxState::TYPE_NAME,
            Header::TYPE_NAME,
            Time::TYPE_NAME,
        ] {
            assert!(ros2msg(t).is_some(), "{t}");
        }
        assert_eq!(ros2msg(Time::TYPE_NAME).unwrap(), BUILTIN_INTERFACES_TIME);
        assert!(ros2msg("gearbox_msgs/msg/Nope").is_none());
    }

    /// Every .msg file of the interface package has its definition here, with its text (a
    /// new message type without one could not be recorded).
    #[test]
    fn every_msg_file_of_the_package_is_known() {
        let dir = concat!(env!("CARGO_MANIFEST_DIR"), "/msg/msg");
        let mut n = 0;
        for e in std::fs::read_dir(dir).unwrap() {
            let path = e.unwrap().path();
            let stem = path.file_stem().unwrap().to_str().unwrap().to_string();
            let text = std::fs::read_to_string(&path).unwrap();
            let name = format!("gearbox_msgs/msg/{stem}");
            assert_eq!(definition(&name), Some(text.as_str()), "{name}");
            assert!(ros2msg(&name).is_some(), "{name}");
            n += 1;
        }
        assert_eq!(n, 7);
    }

    #[test]
    fn dependency_parser_handles_arrays_and_bare_names() {
        let deps = dependencies(
            "p",
            "Foo[] a\nq/Bar[<=3] b\nint32 X=1\nHeader h\nstring<=5 s\n# c/D e\n",
        );
        assert_eq!(deps, ["p/Foo", "q/Bar", "std_msgs/Header"]);
    }
}
