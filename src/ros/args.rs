//! The standard ROS 2 command-line arguments (`--ros-args … [--]`) and environment
//! (`ROS_DOMAIN_ID`, `ROS_LOCALHOST_ONLY`, `ROS_AUTOMATIC_DISCOVERY_RANGE`,
//! `RMW_IMPLEMENTATION`), as rcl reads them.

use std::path::PathBuf;

/// What the `--ros-args` sections say.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct RosArgs {
    /// `-p name:=value` (value as YAML), in order.
    pub params: Vec<(String, String)>,
    /// `--params-file FILE`, in order.
    pub params_files: Vec<PathBuf>,
    /// `-r __ns:=/ns`.
    pub namespace: Option<String>,
    /// `-r __node:=name`.
    pub node_name: Option<String>,
    /// `-r from:=to` topic remaps.
    pub remaps: Vec<(String, String)>,
    /// `--log-level LEVEL` (rcl levels: debug, info, warn, error, fatal).
    pub log_level: Option<String>,
}

/// A `--ros-args` section that cannot be read.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum RosArgsError {
    #[error("--ros-args: `{flag}` needs a value")]
    MissingValue { flag: String },
    #[error("--ros-args: `{flag} {value}`: expected NAME:=VALUE")]
    NotAssignment { flag: String, value: String },
    #[error("--ros-args: `{arg}` is not a ROS argument this node understands (use -p, --params-file, -r, --log-level)")]
    Unknown { arg: String },
    #[error("--ros-args: namespace `{value}` must start with / and contain only letters, digits, _ and /")]
    BadNamespace { value: String },
    #[error(
        "--ros-args: node name `{value}` must be letters, digits and _, not starting with a digit"
    )]
    BadNodeName { value: String },
}

/// Splits `args` (without the program name) into the application's arguments and the ROS
/// arguments: everything from `--ros-args` up to a lone `--` (or the end) is ROS's.
pub fn split_ros_args(args: Vec<String>) -> (Vec<String>, Vec<String>) {
    let mut app = Vec::new();
    let mut ros = Vec::new();
    let mut in_ros = false;
    for a in args {
        if a == "--ros-args" {
            in_ros = true;
        } else if in_ros && a == "--" {
            in_ros = false;
        } else if in_ros {
            ros.push(a);
        } else {
            app.push(a);
        }
    }
    (app, ros)
}

fn assignment(flag: &str, value: &str) -> Result<(String, String), RosArgsError> {
    value
        .split_once(":=")
        .map(|(a, b)| (a.trim().to_string(), b.trim().to_string()))
        .filter(|(a, _)| !a.is_empty())
        .ok_or_else(|| RosArgsError::NotAssignment {
            flag: flag.to_string(),
            value: value.to_string(),
        })
}

fn valid_node_name(s: &str) -> bool {
    !s.is_empty()
        && s.chars().all(|c| c.is_ascii_alphanumeric() || c == '_')
        && !s.starts_with(|c: char| c.is_ascii_digit())
}

pub(crate) fn valid_namespace(s: &str) -> bool {
    s.starts_with('/')
        && (s == "/"
            || (!s.ends_with('/')
                && s[1..].split('/').all(|t| {
                    !t.is_empty()
                        && t.chars().all(|c| c.is_ascii_alphanumeric() || c == '_')
                        && !t.starts_with(|c: char| c.is_ascii_digit())
                })))
}

/// Parses the ROS arguments (the second half of [`split_ros_args`]).
pub fn parse_ros_args(ros: &[String]) -> Result<RosArgs, RosArgsError> {
    let mut out = RosArgs::default();
    let mut it = ros.iter();
    while let Some(flag) = it.next() {
        let mut value = || {
            it.next()
                .cloned()
                .ok_or_else(|| RosArgsError::MissingValue { flag: flag.clone() })
        };
        match flag.as_str() {
            "-p" | "--param" => {
                let v = value()?;
                out.params.push(assignment(flag, &v)?);
            }
            "--params-file" => out.params_files.push(PathBuf::from(value()?)),
            "-r" | "--remap" => {
                let v = value()?;
                let (from, to) = assignment(flag, &v)?;
                // `node_name:__ns:=…` targets one node; this process has one.
                let key = from.rsplit(':').next().unwrap_or(&from).to_string();
                match key.as_str() {
                    "__ns" => {
                        if !valid_namespace(&to) {
                            return Err(RosArgsError::BadNamespace { value: to });
                        }
                        out.namespace = Some(to);
                    }
                    "__node" | "__name" => {
                        if !valid_node_name(&to) {
                            return Err(RosArgsError::BadNodeName { value: to });
                        }
                        out.node_name = Some(to);
                    }
                    _ => out.remaps.push((key, to)),
                }
            }
            "--log-level" => out.log_level = Some(value()?),
            "--enclave" => {
                value()?;
            }
            "--disable-rosout-logs" | "--disable-stdout-logs" | "--disable-external-lib-logs" => {}
            other => {
                return Err(RosArgsError::Unknown {
                    arg: other.to_string(),
                })
            }
        }
    }
    Ok(out)
}

/// How far discovery reaches.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum DiscoveryRange {
    /// This host only (loopback interface).
    Localhost,
    /// The whole network.
    Subnet,
}

/// Which request/reply mapping the parameter services speak.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ServiceFlavour {
    /// `rmw_fastrtps_cpp` (ROS 2's default) and Connext: the "Enhanced" RPC-over-DDS mapping.
    FastDds,
    /// `rmw_cyclonedds_cpp`: a 16-byte request header in the payload.
    Cyclone,
}

/// The ROS 2 environment of the process.
#[derive(Debug, Clone, PartialEq)]
pub struct RosEnv {
    pub domain_id: u16,
    pub range: DiscoveryRange,
    pub flavour: ServiceFlavour,
}

/// Reads the environment with `get` (e.g. `|k| std::env::var(k).ok()`).
pub fn ros_env(get: impl Fn(&str) -> Option<String>) -> Result<RosEnv, String> {
    let domain_id = match get("ROS_DOMAIN_ID").filter(|s| !s.trim().is_empty()) {
        None => 0,
        Some(s) => match s.trim().parse::<u16>() {
            Ok(d) if d <= 232 => d,
            _ => {
                return Err(format!(
                    "ROS_DOMAIN_ID=`{s}`: must be an integer in [0, 232]"
                ))
            }
        },
    };
    let localhost_only = get("ROS_LOCALHOST_ONLY").is_some_and(|s| s.trim() == "1");
    let range = match get("ROS_AUTOMATIC_DISCOVERY_RANGE")
        .map(|s| s.trim().to_ascii_uppercase())
        .as_deref()
    {
        Some("LOCALHOST") | Some("OFF") => DiscoveryRange::Localhost,
        Some("SUBNET") | Some("SYSTEM_DEFAULT") | Some("") | None => {
            if localhost_only {
                DiscoveryRange::Localhost
            } else {
                DiscoveryRange::Subnet
            }
        }
        Some(other) => {
            return Err(format!(
                "ROS_AUTOMATIC_DISCOVERY_RANGE=`{other}`: must be LOCALHOST, SUBNET, OFF or SYSTEM_DEFAULT"
            ))
        }
    };
    let flavour = match get("RMW_IMPLEMENTATION").as_deref().map(str::trim) {
        Some("rmw_cyclonedds_cpp") => ServiceFlavour::Cyclone,
        _ => ServiceFlavour::FastDds,
    };
    Ok(RosEnv {
        domain_id,
        range,
        flavour,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn s(v: &[&str]) -> Vec<String> {
        v.iter().map(|x| x.to_string()).collect()
    }

    #[test]
    fn ros_args_are_split_and_parsed() {
        let (app, ros) = split_ros_args(s(&[
            "run",
            "--duration",
            "5",
            "--ros-args",
            "-p",
            "speed_rpm:=3000",
            "--params-file",
            "f.yaml",
            "-r",
            "__ns:=/plant/gearbox",
            "-r",
            "gearbox_sim:__node:=gb1",
            "--",
            "--set",
            "wear_cycles=1e8",
        ]));
        assert_eq!(
            app,
            s(&["run", "--duration", "5", "--set", "wear_cycles=1e8"])
        );
        let r = parse_ros_args(&ros).unwrap();
        assert_eq!(r.params, vec![("speed_rpm".into(), "3000".into())]);
        assert_eq!(r.params_files, vec![PathBuf::from("f.yaml")]);
        assert_eq!(r.namespace.as_deref(), Some("/plant/gearbox"));
        assert_eq!(r.node_name.as_deref(), Some("gb1"));
    }

    #[test]
    fn bad_ros_args_name_the_argument() {
        let e = parse_ros_args(&s(&["-p", "speed_rpm=3"])).unwrap_err();
        assert!(e.to_string().contains("NAME:=VALUE"), "{e}");
        let e = parse_ros_args(&s(&["-r", "__ns:=relative"])).unwrap_err();
        assert!(e.to_string().contains("must start with /"), "{e}");
        let e = parse_ros_args(&s(&["--frobnicate"])).unwrap_err();
        assert!(e.to_string().contains("--frobnicate"), "{e}");
        let e = parse_ros_args(&s(&["-p"])).unwrap_err();
        assert!(e.to_string().contains("needs a value"), "{e}");
    }

    #[test]
    fn environment_is_read_as_rcl_does() {
        let env = |pairs: &'static [(&'static str, &'static str)]| {
            move |k: &str| {
                pairs
                    .iter()
                    .find(|(a, _)| *a == k)
                    .map(|(_, b)| b.to_string())
            }
        };
        let e = ros_env(env(&[])).unwrap();
        assert_eq!(e.domain_id, 0);
        assert_eq!(e.range, DiscoveryRange::Subnet);
        assert_eq!(e.flavour, ServiceFlavour::FastDds);
        let e = ros_env(env(&[
            ("ROS_DOMAIN_ID", "42"),
            ("ROS_LOCALHOST_ONLY", "1"),
            ("RMW_IMPLEMENTATION", "rmw_cyclonedds_cpp"),
        ]))
        .unwrap();
        assert_eq!(
            (e.domain_id, e.range, e.flavour),
            (42, DiscoveryRange::Localhost, ServiceFlavour::Cyclone)
        );
        let e = ros_env(env(&[("ROS_AUTOMATIC_DISCOVERY_RANGE", "localhost")])).unwrap();
        assert_eq!(e.range, DiscoveryRange::Localhost);
        assert!(ros_env(env(&[("ROS_DOMAIN_ID", "300")]))
            .unwrap_err()
            .contains("ROS_DOMAIN_ID"));
    }
}
