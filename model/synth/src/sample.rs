//! One benchmark sample, end to end: draw the trajectory, scene, category and gyroscope from
//! the sample's seed, render both rolling-shutter frames, apply the weather, compute the
//! ground truth, and sample the gyro into a gyrofuse recording.

use std::sync::Arc;

use gyrofuse_core::log::recording::{write_header, write_record};
use gyrofuse_core::log::{CameraRecord, FrameRecord, GyroKind, Record};
use gyrofuse_core::{DeviceToCamera, GyroSample, LensFacing, ReadoutDirection, RowInstant};

use crate::error::SynthError;
use crate::imu::{self, GyroModel};
use crate::motion::{CameraMotion, ShakeRanges};
use crate::render::{RenderOptions, render};
use crate::rng::Rng;
use crate::scene::{Scene, SceneRanges};
use crate::texture::Photo;
use crate::truth::{Pair, Truth};
use crate::view::{Capture, Pinhole};
use crate::weather::{Category, Weather};
use gyrofuse_io::profile::{CameraProfile, CameraSpec, IntrinsicsSpec};

/// The trajectory's `t = 0` on the camera clock, ns (a phone 1000 s after boot).
pub const ORIGIN_NS: i64 = 1_000_000_000_000;
/// Frame a's `android.sensor.timestamp`, ns after the origin.
pub(crate) const FRAME_A_AFTER_ORIGIN_NS: i64 = 200_000_000;
/// Gyro samples extend this far beyond the pair's exposure on both sides, ns.
pub(crate) const GYRO_MARGIN_NS: i64 = 100_000_000;
/// Matched points a sample must have (the paper's labels have 6 per image).
pub const MIN_POINTS: usize = 6;
/// Scenes drawn for a sample before it fails with [`SynthError::NoMatchableScene`].
pub(crate) const ATTEMPTS: u64 = 8;

/// What every sample of a dataset shares.
#[derive(Clone, Debug)]
pub struct SynthConfig {
    /// The camera (stream intrinsics and sensor orientation; readout top to bottom).
    pub profile: CameraProfile,
    /// The dataset's seed.
    pub seed: u64,
    /// Gyro rate, Hz.
    pub gyro_rate_hz: f64,
    /// A perfect gyroscope (no noise, bias, jitter, offset) instead of a drawn one.
    pub ideal_gyro: bool,
    /// Camera translation (off: rotation about the camera centre only).
    pub translation: bool,
    /// Scene ranges (movers, planes).
    pub scene: SceneRanges,
    /// Hand-shake ranges.
    pub shake: ShakeRanges,
    /// Frame interval, ns.
    pub frame_interval_ns: i64,
    /// Rendering quality; `blur_samples > 1` turns motion blur on (rows then count at
    /// mid-exposure).
    pub render: RenderOptions,
    /// Photographs to texture surfaces with (none: procedural only).
    pub photos: Vec<Arc<Photo>>,
}

impl SynthConfig {
    /// Defaults around `profile`: 1 kHz phone-grade gyro, translation and movers on, 30 fps,
    /// 2×2 supersampling, no blur, procedural textures.
    pub fn new(profile: CameraProfile, seed: u64) -> Self {
        Self {
            profile,
            seed,
            gyro_rate_hz: 1000.0,
            ideal_gyro: false,
            translation: true,
            scene: SceneRanges::DEFAULT,
            shake: ShakeRanges::HANDHELD,
            frame_interval_ns: 33_333_333,
            render: RenderOptions::default(),
            photos: Vec::new(),
        }
    }

    /// The pinhole camera, sensor orientation and facing of the profile, or why it cannot be
    /// rendered.
    pub fn camera(&self) -> Result<(Pinhole, u32, bool), SynthError> {
        let spec = &self.profile.spec;
        let IntrinsicsSpec::Stream(k) = spec.intrinsics else {
            return Err(SynthError::Camera(
                "synth needs a profile with [intrinsics] at the stream size",
            ));
        };
        let DeviceToCamera::SensorOrientation { degrees, facing } = spec.orientation else {
            return Err(SynthError::Camera(
                "synth needs a profile with sensor_orientation and facing",
            ));
        };
        if spec.readout_direction != ReadoutDirection::TopToBottom {
            return Err(SynthError::Camera("synth renders top-to-bottom readouts only"));
        }
        Ok((
            Pinhole::new(spec.width as usize, spec.height as usize, k),
            degrees,
            facing == LensFacing::Back,
        ))
    }

    /// The gyroscope of one sample or sequence at `rate_hz`: ideal, or drawn from `rng`.
    pub(crate) fn gyro_model(&self, rate_hz: f64, rng: &mut Rng) -> GyroModel {
        if self.ideal_gyro { GyroModel::ideal(rate_hz) } else { GyroModel::draw(rate_hz, rng) }
    }

    /// The camera as a recording declares it: the profile's nominal values, rows taken at
    /// mid-exposure when blur is on.
    pub(crate) fn declared_spec(&self) -> CameraSpec {
        // The nominal offset, not the true one: like a phone whose camera and gyro both report
        // CLOCK_BOOTTIME but differ by an unknown latency, the residual is an error the methods
        // must live with (or estimate). The true offset is in meta.json.
        let blur = self.render.blur_samples > 1;
        CameraSpec {
            gyro_time_offset_ns: self.profile.spec.gyro_time_offset_ns,
            row_instant: if blur { RowInstant::MidExposure } else { RowInstant::ExposureStart },
            ..self.profile.spec
        }
    }
}

/// One rendered sample.
#[derive(Clone, Debug)]
pub struct Sample {
    /// Its index in the dataset.
    pub index: usize,
    /// Its own seed (from the dataset's seed and the index).
    pub seed: u64,
    /// Its category.
    pub category: Category,
    /// Frames a and b, interleaved 8-bit sRGB.
    pub frames: [Vec<u8>; 2],
    /// The ground truth.
    pub truth: Truth,
    /// The gyrofuse recording: camera, both capture results (numbers 1 and 2), the gyro.
    pub recording: String,
    /// Parameters worth recording in `meta.json`.
    pub meta: serde_json::Value,
}

/// The seed of sample `index`.
pub fn sample_seed(dataset_seed: u64, index: usize) -> u64 {
    let mut r = Rng::new(dataset_seed, index as u64 + 1);
    r.next_u64()
}

/// Renders sample `index` of `category`.
pub fn generate(
    config: &SynthConfig,
    index: usize,
    category: Category,
) -> Result<Sample, SynthError> {
    let (camera, degrees, back) = config.camera()?;
    let m = imu::device_to_camera(degrees, back);
    let seed = sample_seed(config.seed, index);
    // A scene whose static part shows fewer than MIN_POINTS matchable points is redrawn.
    for attempt in 0..ATTEMPTS {
        let streams = Streams { seed, attempt };
        let shot = Shot::draw(config, &camera, category, &streams);
        let skew = config.profile.readout_ns;
        let a_ns = ORIGIN_NS + FRAME_A_AFTER_ORIGIN_NS;
        let b_ns = a_ns + config.frame_interval_ns;
        let (ca, cb) = (shot.capture(config, a_ns, skew), shot.capture(config, b_ns, skew));
        let pair =
            Pair { scene: &shot.scene, motion: &shot.motion, camera: &camera, a: &ca, b: &cb };
        let truth = pair.truth(&mut streams.get(4));
        if truth.points.len() < MIN_POINTS {
            continue;
        }
        let weather = Weather::draw(category, &mut streams.get(5));
        let frames =
            [&ca, &cb].map(|c| render(&shot.scene, &shot.motion, &camera, c, &config.render));
        let frames = [
            weather.apply(&frames[0], &mut streams.get(6)),
            weather.apply(&frames[1], &mut streams.get(7)),
        ];

        let gyro_model = config.gyro_model(config.gyro_rate_hz, &mut streams.get(8));
        let window = (a_ns - GYRO_MARGIN_NS, b_ns + skew + shot.exposure_ns + GYRO_MARGIN_NS);
        let gyro =
            imu::sample(&shot.motion, &m, &gyro_model, ORIGIN_NS, window, &mut streams.get(9));
        let recording = recording_text(
            &config.declared_spec(),
            &[(1, a_ns), (2, b_ns)],
            shot.exposure_ns,
            config.frame_interval_ns,
            skew,
            &gyro,
        );
        let mut meta = shot.meta(config, &camera, &streams, category, &weather, &gyro_model);
        meta["index"] = index.into();
        meta["rolling_shutter_skew_ns"] = skew.into();
        meta["moving_fraction"] = truth.moving_fraction.into();
        meta["valid_fraction"] =
            (truth.valid.iter().filter(|v| **v).count() as f64 / truth.valid.len() as f64).into();
        meta["gyro"]["time_offset_ns"] = gyro_model.offset_ns.into();
        meta["gyro"]["declared_time_offset_ns"] = config.profile.spec.gyro_time_offset_ns.into();
        return Ok(Sample { index, seed, category, frames, truth, recording, meta });
    }
    Err(SynthError::NoMatchableScene { index, attempts: ATTEMPTS, min_points: MIN_POINTS })
}

/// The random streams of one attempt at a sample or a sequence: stream `k` is
/// `Rng::new(seed, k + 16 · attempt)`, so that every part of the sample (motion 1, scene 2,
/// exposure 3, matched points 4, weather 5, the frames' noise 6 and 7, the gyro's errors 8 and
/// noise 9) draws from its own stream and a redrawn scene changes them all.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Streams {
    pub(crate) seed: u64,
    pub(crate) attempt: u64,
}

impl Streams {
    /// Stream `k` of this attempt.
    pub(crate) fn get(&self, k: u64) -> Rng {
        Rng::new(self.seed, k + 16 * self.attempt)
    }

    /// Stream `k` of frame or pair `i` of a sequence, apart from every stream of [`Self::get`].
    pub(crate) fn of(&self, k: u64, i: usize) -> Rng {
        Rng::new(self.seed, k + 16 * self.attempt + ((i as u64 + 1) << 32))
    }
}

/// What an attempt draws first: the camera's trajectory, the scene and the exposure.
#[derive(Clone, Debug)]
pub(crate) struct Shot {
    pub(crate) motion: CameraMotion,
    pub(crate) scene: Scene,
    pub(crate) exposure_ns: i64,
}

impl Shot {
    /// Draws the trajectory (stream 1), the scene (2) and the exposure of `category` (3).
    pub(crate) fn draw(
        config: &SynthConfig,
        camera: &Pinhole,
        category: Category,
        streams: &Streams,
    ) -> Self {
        let motion = CameraMotion::shake(&mut streams.get(1), &config.shake, config.translation);
        let scene = Scene::random(
            &mut streams.get(2),
            &config.scene,
            camera.k[(0, 0)],
            camera.half_fov(),
            &config.photos,
        );
        let mut timing = streams.get(3);
        let exposure_ms = match category {
            Category::Dark => timing.range(16.0, 33.0),
            _ => timing.log_range(1.0, 12.0),
        };
        Self { motion, scene, exposure_ns: (exposure_ms * 1e6).round() as i64 }
    }

    /// The capture of a frame whose `android.sensor.timestamp` is `ns` (camera clock) and whose
    /// rows are read out over `skew_ns`.
    pub(crate) fn capture(&self, config: &SynthConfig, ns: i64, skew_ns: i64) -> Capture {
        Capture {
            start: (ns - ORIGIN_NS) as f64 * 1e-9,
            skew: skew_ns as f64 * 1e-9,
            exposure: self.exposure_ns as f64 * 1e-9,
            mid_exposure: config.render.blur_samples > 1,
        }
    }

    /// The parameters a sample and a sequence both record in `meta.json`.
    pub(crate) fn meta(
        &self,
        config: &SynthConfig,
        camera: &Pinhole,
        streams: &Streams,
        category: Category,
        weather: &Weather,
        gyro: &GyroModel,
    ) -> serde_json::Value {
        let surfaces = &self.scene.surfaces;
        serde_json::json!({
            "seed": streams.seed,
            "attempt": streams.attempt,
            "category": category.name(),
            "camera": config.profile.name,
            "width": camera.width,
            "height": camera.height,
            "frame_interval_ns": config.frame_interval_ns,
            "exposure_ns": self.exposure_ns,
            "motion_blur": config.render.blur_samples > 1,
            "translation": config.translation,
            "surfaces": surfaces.len(),
            "moving_surfaces": surfaces.iter().filter(|s| s.motion.is_moving()).count(),
            "weather": format!("{weather:?}"),
            "gyro": {
                "rate_hz": gyro.rate_hz,
                "noise_rad_s": gyro.noise,
                "bias_rad_s": gyro.bias,
                "bias_walk_rad_s_per_sqrt_s": gyro.bias_walk,
                "jitter_ns": gyro.jitter_ns,
            },
        })
    }
}

/// The gyrofuse recording of a sample or a sequence: camera, frames `(number, timestamp)`, the
/// gyro.
pub(crate) fn recording_text(
    spec: &CameraSpec,
    frames: &[(u64, i64)],
    exposure_ns: i64,
    frame_duration_ns: i64,
    skew_ns: i64,
    gyro: &[(i64, [f64; 3])],
) -> String {
    // Writing into a String cannot fail.
    let mut out = String::new();
    let _ = write_header(&mut out);
    let mut put = |r: Record| {
        let _ = write_record(&mut out, &r);
    };
    for c in spec.to_records() {
        put(Record::Camera(c));
    }
    put(Record::Camera(CameraRecord::TimestampSource(
        gyrofuse_core::log::TimestampSource::Realtime,
    )));
    for &(number, t) in frames {
        put(Record::Frame(FrameRecord {
            number: Some(number),
            exposure_ns: Some(exposure_ns),
            frame_duration_ns: Some(frame_duration_ns),
            rolling_shutter_skew_ns: Some(skew_ns),
            ..FrameRecord::at(t)
        }));
    }
    for &(t, rate) in gyro {
        put(Record::Gyro(GyroSample::new(t, rate), GyroKind::Calibrated));
    }
    out
}
