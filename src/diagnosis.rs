//! What a diagnosis tool knows of this gearbox and computes from its telemetry (pure: no I/O,
//! no threads, no clocks):
//!
//! - the bearings' geometry ([`bearing_geometries`]) and the options of the condition report
//!   ([`condition_options`]): `gearbox-sim analyze` and the node's live indicators take both
//!   from here, so the two agree on the same samples;
//! - [`LiveIndicators`]: the condition indicators of every accelerometer over a sliding window
//!   of its stream, as `gearbox_msgs/msg/VibrationIndicators` messages at a fixed rate in
//!   stream time (every `hop` samples), computed by
//!   [`crate::analysis::condition::condition_report_with`] — the function `analyze` calls.
//!
//! The shaft speed is measured as a diagnosis tool measures it: from the tachometer pulses
//! inside the window ([`shaft_frequency_from_pulses`]), never from the ground truth. The
//! envelope band of highest spectral kurtosis is chosen on a sensor's first window and again
//! once a second (every `rate` windows) and kept in between, as a monitoring system keeps its
//! band: choosing it tries ~25 bands, reading one costs two inverse transforms. Each message
//! names its band, so `analyze --skip … --duration … --band LOW:HIGH` reproduces it.

use std::collections::{BTreeMap, VecDeque};

use crate::analysis::condition::{
    condition_report_with, shaft_frequency_from_pulses, BearingInput, ConditionOptions, ShaftInput,
};
use crate::config::Params;
use crate::dynamics::bearing_kinematics::{shaft_of_bearing, BearingGeometry};
use crate::msgs::{Header, Time, VibrationIndicators};
use crate::telemetry::{TelemetryMessage, MIN_DECIMATION};

/// Mesh harmonics the live indicators read (f_m and 2 f_m).
pub const LIVE_HARMONICS: usize = 2;

/// The four bearings: (name, shaft "pinion" or "wheel", geometry), bearing1 … bearing4.
pub fn bearing_geometries(p: &Params) -> Vec<(String, &'static str, BearingGeometry)> {
    (1..=4)
        .map(|n| {
            let s = shaft_of_bearing(n);
            let b = &p.dynamics.bearings[s];
            (
                format!("bearing{n}"),
                if s == 0 { "pinion" } else { "wheel" },
                BearingGeometry::new(
                    b.rollers,
                    b.roller_diameter,
                    b.pitch_radius,
                    b.contact_angle,
                ),
            )
        })
        .collect()
}

/// Delay of the acquisition chain between the shaft's position and the samples at output rate
/// `sample_rate` (Hz), s: the anti-alias FIR's group delay of the first sensor's chain at the
/// telemetry's internal rate of [`MIN_DECIMATION`] samples per output sample (0 without
/// sensors).
pub fn chain_delay(params: &Params, sample_rate: f64) -> f64 {
    params
        .telemetry
        .sensors
        .first()
        .and_then(|spec| {
            let d = MIN_DECIMATION;
            crate::sensor::piezo::PiezoChain::new(spec.piezo.clone(), d as f64 * sample_rate, d)
                .ok()
        })
        .map_or(0.0, |c| c.delay())
}

/// The condition report's options for this gearbox: `harmonics` mesh lines, the bearings'
/// envelope lines at the shaft frequencies `shafts` (Hz, pinion and wheel; none without), the
/// envelope band (`None`: the band of highest spectral kurtosis), the chain delay at
/// `sample_rate` (Hz) and the tooth convention (an event on the tooth in the middle of its
/// engagement, half the total contact ratio).
pub fn condition_options(
    params: &Params,
    shafts: Option<[f64; 2]>,
    sample_rate: f64,
    harmonics: usize,
    band: Option<(f64, f64)>,
) -> ConditionOptions {
    let bearings = match shafts {
        Some(f) => bearing_geometries(params)
            .into_iter()
            .map(|(name, shaft, geometry)| BearingInput {
                name,
                shaft: shaft.into(),
                shaft_frequency: if shaft == "pinion" { f[0] } else { f[1] },
                geometry,
            })
            .collect(),
        None => Vec::new(),
    };
    ConditionOptions {
        harmonics,
        bearings,
        envelope_band: band,
        chain_delay: chain_delay(params, sample_rate),
        engagement_centre: 0.5 * params.geometry().eps_total(),
    }
}

/// Bad settings of [`LiveIndicators`].
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum IndicatorError {
    #[error("indicator_rate_hz {0}: must be > 0 and at most the block rate")]
    Rate(f64),
    #[error("indicator_window_samples {0}: must be at least 64")]
    Window(usize),
}

/// One sensor's sliding window.
struct SensorWindow {
    /// The last samples of the stream, oldest first.
    ring: VecDeque<f32>,
    /// Stream index of `ring[0]`.
    ring_start: u64,
    /// Stamp of the stream's sample 0 as extrapolated from the latest block, ns (samples are
    /// 1/f_s apart).
    origin_ns: f64,
    sample_rate: f64,
    frame_id: String,
    unit: String,
    /// Stream index (exclusive end) of the next window.
    next_end: u64,
    /// The envelope band in use, Hz, and the windows left before it is chosen again.
    band: Option<(f64, f64)>,
    band_age: usize,
}

/// Sliding-window condition indicators of every accelerometer of a telemetry stream.
pub struct LiveIndicators {
    params: Params,
    window: usize,
    rate_hz: f64,
    sensors: BTreeMap<String, SensorWindow>,
    /// Pulse times per shaft, ns, ascending, with pulses per revolution.
    pulses: BTreeMap<String, (u32, VecDeque<u64>)>,
}

impl LiveIndicators {
    /// Indicators over windows of `window` samples, `rate_hz` windows per second of stream
    /// time (the window ends every round(f_s / rate) samples), for the gearbox `params`.
    pub fn new(params: &Params, rate_hz: f64, window: usize) -> Result<Self, IndicatorError> {
        let block_rate = params.telemetry.sample_rate / params.telemetry.block_samples as f64;
        if !(rate_hz.is_finite() && rate_hz > 0.0 && rate_hz <= block_rate * (1.0 + 1e-9)) {
            return Err(IndicatorError::Rate(rate_hz));
        }
        if window < 64 {
            return Err(IndicatorError::Window(window));
        }
        Ok(Self {
            params: params.clone(),
            window,
            rate_hz,
            sensors: BTreeMap::new(),
            pulses: BTreeMap::new(),
        })
    }

    /// Samples between two windows' ends at sample rate `fs`, Hz.
    fn hop(&self, fs: f64) -> u64 {
        ((fs / self.rate_hz).round() as u64).max(1)
    }

    /// Takes one block's messages (as published) and returns the indicators of every window
    /// that ends in it. Tachometer pulses are taken first, so a window sees the pulses of the
    /// block it ends in. A gap in a sensor's stream starts its window afresh.
    /// The indicators a recording of `params` carries (`indicator_rate_hz`,
    /// `indicator_window_samples`, as the node publishes them), or `None` when the rate is 0.
    pub fn for_recording(params: &Params) -> Result<Option<Self>, IndicatorError> {
        let n = &params.node;
        (n.indicator_rate_hz > 0.0)
            .then(|| Self::new(params, n.indicator_rate_hz, n.indicator_window_samples))
            .transpose()
    }

    /// [`Self::push`], the windows that end in `block` appended to it as
    /// `accel/<sensor>/indicators` messages.
    pub fn append_to(&mut self, block: &mut Vec<TelemetryMessage>) {
        let out = self.push(block);
        block.extend(out.into_iter().map(TelemetryMessage::Indicators));
    }

    pub fn push(&mut self, messages: &[TelemetryMessage]) -> Vec<VibrationIndicators> {
        let mut latest_ns = 0u64;
        for m in messages {
            if let TelemetryMessage::Tacho(t) = m {
                let entry = self
                    .pulses
                    .entry(t.shaft.clone())
                    .or_insert_with(|| (t.pulses_per_rev, VecDeque::new()));
                entry.0 = t.pulses_per_rev;
                for p in &t.pulse_times {
                    let ns = p.as_nanos();
                    if entry.1.back().is_none_or(|&last| ns > last) {
                        entry.1.push_back(ns);
                    }
                }
                latest_ns = latest_ns.max(t.header.stamp.as_nanos());
            }
        }
        let mut out = Vec::new();
        for m in messages {
            let TelemetryMessage::Acceleration(a) = m else {
                continue;
            };
            let fs = a.sample_rate;
            let hop = self.hop(fs);
            let window = self.window as u64;
            let first_ns = a.header.stamp.as_nanos() as f64;
            let origin_ns = first_ns - a.first_sample_index as f64 * 1e9 / fs;
            // The first window of a run of samples ends at the first multiple of the hop that
            // holds a whole window of it.
            let first_end = (a.first_sample_index + window).div_ceil(hop) * hop;
            let w = self
                .sensors
                .entry(a.sensor_id.clone())
                .or_insert_with(|| SensorWindow {
                    ring: VecDeque::new(),
                    ring_start: a.first_sample_index,
                    origin_ns,
                    sample_rate: fs,
                    frame_id: a.header.frame_id.clone(),
                    unit: a.unit.clone(),
                    next_end: first_end,
                    band: None,
                    band_age: 0,
                });
            let end = w.ring_start + w.ring.len() as u64;
            if a.first_sample_index != end || w.sample_rate != fs {
                w.ring.clear();
                w.ring_start = a.first_sample_index;
                w.sample_rate = fs;
                w.next_end = first_end;
                w.band_age = 0;
            }
            w.origin_ns = origin_ns;
            w.ring.extend(a.samples.iter().copied());
            let end = w.ring_start + w.ring.len() as u64;
            while w.next_end <= end {
                let start = w.next_end - window;
                let from = (start - w.ring_start) as usize;
                let signal: Vec<f64> = w
                    .ring
                    .range(from..from + self.window)
                    .map(|&v| v as f64)
                    .collect();
                let t0_ns = w.origin_ns + start as f64 * 1e9 / fs;
                let t1_ns = w.origin_ns + w.next_end as f64 * 1e9 / fs;
                // The band of highest spectral kurtosis is chosen on the first window and again
                // once a second; in between the band is kept (one band instead of ~25 tried).
                if w.band_age == 0 {
                    w.band = None;
                }
                if let Some(ind) = indicators(
                    &self.params,
                    &self.pulses,
                    &signal,
                    fs,
                    (t0_ns, t1_ns),
                    a,
                    (w.frame_id.as_str(), w.unit.as_str()),
                    start,
                    w.band,
                ) {
                    if ind.envelope_band_high_hz > ind.envelope_band_low_hz {
                        w.band = Some((ind.envelope_band_low_hz, ind.envelope_band_high_hz));
                    }
                    out.push(ind);
                }
                w.band_age = (w.band_age + 1) % (self.rate_hz.round() as usize).max(1);
                w.next_end += hop;
            }
            // Keep what the next window needs.
            let keep_from = w.next_end.saturating_sub(window).max(w.ring_start);
            let drop = ((keep_from - w.ring_start) as usize).min(w.ring.len());
            w.ring.drain(..drop);
            w.ring_start += drop as u64;
            latest_ns = latest_ns.max(first_ns as u64);
        }
        // Pulses older than two windows before the newest sample are no longer needed.
        let horizon = self
            .sensors
            .values()
            .map(|w| 2.0 * self.window as f64 * 1e9 / w.sample_rate)
            .fold(0.0f64, f64::max) as u64;
        for (_, p) in self.pulses.values_mut() {
            while p.len() > 2 && p.front().is_some_and(|&t| t + horizon < latest_ns) {
                p.pop_front();
            }
        }
        out
    }
}

/// The pinion and wheel shafts at `f` (Hz) without revolution times (no time-synchronous
/// average: a window of a fraction of a second holds a few revolutions at best).
fn untimed_shafts(params: &Params, f: [f64; 2]) -> [ShaftInput<'static>; 2] {
    [
        ShaftInput {
            name: "pinion",
            frequency: f[0],
            teeth: params.gear.z1 as usize,
            revolution_times: &[],
        },
        ShaftInput {
            name: "wheel",
            frequency: f[1],
            teeth: params.gear.z2 as usize,
            revolution_times: &[],
        },
    ]
}

/// The indicators of one window (`signal`, sampled at `fs` Hz, spanning `span` ns on the
/// stream's clock, starting at stream index `start`); `None` if the analysis refuses the
/// window (it never does for finite samples of at least 64).
#[allow(clippy::too_many_arguments)]
fn indicators(
    params: &Params,
    pulses: &BTreeMap<String, (u32, VecDeque<u64>)>,
    signal: &[f64],
    fs: f64,
    span: (f64, f64),
    block: &crate::msgs::AccelerationBlock,
    (frame_id, unit): (&str, &str),
    start: u64,
    band: Option<(f64, f64)>,
) -> Option<VibrationIndicators> {
    let (z1, z2) = (params.gear.z1 as f64, params.gear.z2 as f64);
    let in_window = |shaft: &str| -> Option<f64> {
        let (ppr, p) = pulses.get(shaft)?;
        let times: Vec<f64> = p
            .iter()
            .filter(|&&t| (t as f64) >= span.0 && (t as f64) < span.1)
            .map(|&t| t as f64 * 1e-9)
            .collect();
        shaft_frequency_from_pulses(&times, *ppr)
    };
    let shafts = in_window("pinion")
        .map(|f1| [f1, f1 * z1 / z2])
        .or_else(|| in_window("wheel").map(|f2| [f2 * z2 / z1, f2]));
    let options = condition_options(params, shafts, fs, LIVE_HARMONICS, band);
    let shaft_inputs: Vec<ShaftInput<'_>> =
        shafts.map_or(Vec::new(), |f| untimed_shafts(params, f).to_vec());
    let f_m = shafts.map(|s| s[0] * z1);
    let r = condition_report_with(signal, fs, span.0 * 1e-9, f_m, &shaft_inputs, &options).ok()?;
    let line = |k: usize| r.mesh_lines.get(k).map_or(0.0, |l| l.amplitude);
    let ser = |shaft: &str| {
        r.sideband_energy_ratio
            .iter()
            .find(|s| s.shaft == shaft)
            .map_or(0.0, |s| s.ratio)
    };
    let (mut names, mut freqs, mut amps) = (Vec::new(), Vec::new(), Vec::new());
    for b in &r.bearing_lines {
        for l in &b.envelope_lines {
            names.push(format!("{}/{}", b.bearing, l.label));
            freqs.push(l.frequency_hz);
            amps.push(l.amplitude);
        }
    }
    let finite = |v: f64| if v.is_finite() { v } else { 0.0 };
    Some(VibrationIndicators {
        header: Header {
            stamp: Time::from_nanos(span.0.round() as u64),
            frame_id: frame_id.to_string(),
        },
        sensor_id: block.sensor_id.clone(),
        first_sample_index: start,
        window_samples: signal.len() as u32,
        window_s: signal.len() as f64 / fs,
        unit: unit.to_string(),
        rms: finite(r.statistics.rms),
        peak: finite(r.statistics.peak),
        crest_factor: finite(r.statistics.crest_factor),
        kurtosis: finite(r.statistics.kurtosis),
        pinion_shaft_frequency_hz: shafts.map_or(0.0, |s| s[0]),
        mesh_frequency_hz: f_m.unwrap_or(0.0),
        mesh_amplitude: finite(line(0)),
        mesh2_amplitude: finite(line(1)),
        sideband_energy_ratio_pinion: finite(ser("pinion")),
        sideband_energy_ratio_wheel: finite(ser("wheel")),
        envelope_band_low_hz: r.envelope.as_ref().map_or(0.0, |e| e.band_low_hz),
        envelope_band_high_hz: r.envelope.as_ref().map_or(0.0, |e| e.band_high_hz),
        envelope_line_names: names,
        envelope_line_frequencies_hz: freqs,
        envelope_line_amplitudes: amps.into_iter().map(finite).collect(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::load;
    use crate::telemetry::{mesh_tables, Telemetry};

    /// `blocks` blocks of the default telemetry (bearing1_radial and the tachometers only, to
    /// keep the test short).
    fn telemetry_blocks(params: &Params, blocks: usize) -> Vec<Vec<TelemetryMessage>> {
        let mut tele = Telemetry::new(params, mesh_tables(params, 0.0).unwrap()).unwrap();
        let mut out = Vec::new();
        for _ in 0..blocks {
            let mut msgs = Vec::new();
            tele.next_block(&mut msgs).unwrap();
            msgs.retain(|m| match m {
                TelemetryMessage::Acceleration(a) => a.sensor_id == "bearing1_radial",
                TelemetryMessage::Tacho(_) => true,
                _ => false,
            });
            out.push(msgs);
        }
        out
    }

    /// Every window is the condition report of exactly its samples: an independent assembly of
    /// the stream (all blocks concatenated, the speed from every pulse of the run, as `analyze`
    /// takes it) gives the same statistics to 1e-12 and the same lines within 1e-6 relative
    /// (the speed the window measures from its own pulses differs from the whole run's by the
    /// torsional vibration only). The windows end every f_s / rate samples.
    #[test]
    fn windows_are_the_condition_report_of_their_samples() {
        let params = load(None, &[]).unwrap();
        let (rate, window) = (20.0, 4096usize);
        let blocks = telemetry_blocks(&params, 40);
        let mut live = LiveIndicators::new(&params, rate, window).unwrap();
        let mut got = Vec::new();
        for b in &blocks {
            got.extend(live.push(b));
        }
        // 40 blocks of 512 = 20480 samples; windows end at multiples of 2560 from 5120 on.
        let ends: Vec<u64> = got
            .iter()
            .map(|m| m.first_sample_index + m.window_samples as u64)
            .collect();
        assert_eq!(ends, (2..=8).map(|k| k * 2560).collect::<Vec<u64>>());
        let mut samples = Vec::new();
        let mut pulses = Vec::new();
        let mut stamp0 = 0u64;
        for b in &blocks {
            for m in b {
                match m {
                    TelemetryMessage::Acceleration(a) => {
                        if a.first_sample_index == 0 {
                            stamp0 = a.header.stamp.as_nanos();
                        }
                        samples.extend(a.samples.iter().map(|&v| v as f64));
                    }
                    TelemetryMessage::Tacho(t) if t.shaft == "pinion" => {
                        pulses.extend(t.pulse_times.iter().map(|p| p.as_nanos() as f64 * 1e-9))
                    }
                    _ => {}
                }
            }
        }
        let fs = params.telemetry.sample_rate;
        let f1 =
            shaft_frequency_from_pulses(&pulses, params.telemetry.tacho_pulses_per_rev).unwrap();
        let f2 = f1 * params.gear.z1 as f64 / params.gear.z2 as f64;
        let shafts = untimed_shafts(&params, [f1, f2]);
        let close = |a: f64, b: f64, tol: f64, what: &str| {
            assert!(
                (a - b).abs() <= tol * b.abs().max(1e-12),
                "{what}: {a} vs {b} (relative tolerance {tol})"
            )
        };
        for (i, m) in got.iter().enumerate() {
            let s = m.first_sample_index as usize;
            let x = &samples[s..s + window];
            // The band: of highest spectral kurtosis on the first window (and once a second),
            // kept in between; the reference takes the message's band as a user band.
            let band = (m.envelope_band_low_hz, m.envelope_band_high_hz);
            if i == 0 {
                let auto = condition_options(&params, Some([f1, f2]), fs, LIVE_HARMONICS, None);
                let r = condition_report_with(
                    x,
                    fs,
                    0.0,
                    Some(f1 * params.gear.z1 as f64),
                    &shafts,
                    &auto,
                )
                .unwrap();
                let e = r.envelope.unwrap();
                assert_eq!(band, (e.band_low_hz, e.band_high_hz));
            } else {
                let first = &got[0];
                assert_eq!(
                    band,
                    (first.envelope_band_low_hz, first.envelope_band_high_hz)
                );
            }
            let options =
                condition_options(&params, Some([f1, f2]), fs, LIVE_HARMONICS, Some(band));
            let r = condition_report_with(
                x,
                fs,
                0.0,
                Some(f1 * params.gear.z1 as f64),
                &shafts,
                &options,
            )
            .unwrap();
            close(m.rms, r.statistics.rms, 1e-12, "rms");
            close(m.peak, r.statistics.peak, 1e-12, "peak");
            close(m.kurtosis, r.statistics.kurtosis, 1e-12, "kurtosis");
            close(
                m.crest_factor,
                r.statistics.crest_factor,
                1e-12,
                "crest factor",
            );
            close(m.pinion_shaft_frequency_hz, f1, 1e-6, "f_r");
            close(m.mesh_amplitude, r.mesh_lines[0].amplitude, 1e-6, "A(f_m)");
            close(
                m.mesh2_amplitude,
                r.mesh_lines[1].amplitude,
                1e-6,
                "A(2 f_m)",
            );
            close(
                m.sideband_energy_ratio_pinion,
                r.sideband_energy_ratio[0].ratio,
                1e-6,
                "SER pinion",
            );
            assert_eq!(m.envelope_line_names.len(), 4 * 8);
            assert_eq!(m.envelope_line_names[2], "bearing1/BPFO");
            let bpfo = r.bearing_lines[0].envelope_lines[2].amplitude;
            close(m.envelope_line_amplitudes[2], bpfo, 1e-6, "bearing1 BPFO");
            // The stamp is the window's first sample's.
            let t = stamp0 as f64 + s as f64 * 1e9 / fs;
            assert!((m.header.stamp.as_nanos() as f64 - t).abs() <= 1.0, "stamp");
            assert_eq!(m.window_samples as usize, window);
            assert!(m.mesh_amplitude > 0.0 && m.rms > 0.0);
        }
    }

    /// A gap in the stream (a block left out) starts the window afresh: no window spans it.
    #[test]
    fn a_gap_restarts_the_window() {
        let params = load(None, &[]).unwrap();
        let blocks = telemetry_blocks(&params, 30);
        let mut live = LiveIndicators::new(&params, 20.0, 4096).unwrap();
        let mut got = Vec::new();
        for (i, b) in blocks.iter().enumerate() {
            if i != 12 {
                got.extend(live.push(b));
            }
        }
        // Before the gap (samples 0..6144): the window ending at 5120. After it (from 6656 on):
        // windows need 4096 samples after 6656, so the next ends at 12800 (a multiple of 2560).
        let starts: Vec<u64> = got.iter().map(|m| m.first_sample_index).collect();
        assert_eq!(starts, vec![1024, 12800 - 4096, 15360 - 4096]);
    }

    #[test]
    fn bad_settings_are_refused_with_their_name() {
        let params = load(None, &[]).unwrap();
        let e = LiveIndicators::new(&params, 0.0, 4096).err().unwrap();
        assert!(e.to_string().contains("indicator_rate_hz"), "{e}");
        let e = LiveIndicators::new(&params, 10.0, 10).err().unwrap();
        assert!(e.to_string().contains("indicator_window_samples"), "{e}");
    }
}
