//! Accuracy of the integrators and field modes against a known continuous trajectory.
//!
//! The camera turns with a hand-shake-like angular velocity: three sinusoids per device axis,
//! 0.2–1.0 rad/s, 0.9–12 Hz. A gyro sample is that velocity at its instant, at 200, 412 or
//! 1000 Hz. The reference is the body-rate ODE in camera axes (REFERENCE §2),
//! `q̇ = ½ q ⊗ (0, ω_cam)` with `ω_cam = M ω_device`, whose solution is the time-ordered product
//! `Q(t) = E_1 E_2 ⋯` of `E = exp([ω_cam dt]×)`; it is integrated by classic RK4 on the analytic
//! rate (10 µs steps in the example, 40 µs in the tests, both checked to converge) from a few ms
//! before each frame pair, and `G_ref = C_b C_aᵀ = (Q_a⁻¹ Q_b)ᵀ`. Nothing of the core is used
//! to build it: `M` is REFERENCE §1's matrix, which a test checks the camera model against.
//!
//! The harness (everything above `mod tests`) is shared with `examples/accuracy.rs`, which
//! prints the figures of `docs/accuracy.md`. The tests check bounds derived from the physics;
//! each is derived in the comment of the function that computes it, none was fitted to the
//! measured errors.

use std::f64::consts::TAU;

use gyrofuse_core::rotation::{self, Rotation};
use gyrofuse_core::{
    CameraModel, DeviceToCamera, FieldDirection, FieldSettings, Frame, GyroHistory, GyroSample,
    HistoryConfig, Integrator, Intrinsics, LensFacing, PatchHomographies, PatchLayout,
    ReadoutDirection, RowInstant, write_field,
};
use nalgebra::{Matrix3, Quaternion, UnitQuaternion, Vector3};

/// Stream width, px.
pub const WIDTH: usize = 800;
/// Stream height, px.
pub const HEIGHT: usize = 600;
/// The Mi CC9 Pro's stream intrinsics (`model/cameras/xiaomi-mi-cc9-pro.toml`).
pub const INTRINSICS: Intrinsics =
    Intrinsics { fx: 573.8534, fy: 575.0448, cx: 406.0101, cy: 309.0112, skew: -0.6974 };
/// Its rolling-shutter readout, ns.
pub const SKEW_NS: i64 = 33_312_000;
/// Frame period, ns (29.99 fps): not a multiple of any gyro period, so that the frames meet the
/// samples at every phase.
pub const FRAME_PERIOD_NS: i64 = 33_347_000;
/// The gyro rates measured, Hz (412 Hz is the Mi CC9's).
pub const GYRO_RATES_HZ: [f64; 3] = [200.0, 412.0, 1000.0];
/// RK4 step of the reference, ns.
pub const REFERENCE_STEP_NS: f64 = 10_000.0;
/// Gyro history capacity: 200 pairs at 1 kHz need 6.8k samples.
pub const CAPACITY: usize = 8192;
/// `ω_cam = M ω_device` for a back camera at sensor orientation 90 (REFERENCE §1).
pub const M_BACK_90: Matrix3<f64> = Matrix3::new(0.0, -1.0, 0.0, -1.0, 0.0, 0.0, 0.0, 0.0, -1.0);
/// The f32 error of one field value: `fill_row` forms a handful (< 8) of f32 roundings of
/// numbers below 200 px (coordinates times flow-sized coefficients), each ≤ 2⁻²⁴ relative.
pub const F32_FIELD_PX: f64 = 8.0 * 200.0 / (1u32 << 24) as f64;

const EXPOSURE_NS: i64 = 10_000_000;
const FIRST_FRAME_NS: i64 = 5_000_000_000;
/// Samples start this long before the first frame (and end this long after the last row),
/// offset by an arbitrary phase.
const MARGIN_NS: i64 = 20_000_000;
const GYRO_PHASE_NS: i64 = 370_000;

/// `A sin(2π f t + φ)`, rad/s.
#[derive(Clone, Copy, Debug)]
pub struct Sinusoid {
    /// A, rad/s.
    pub amplitude: f64,
    /// f, Hz.
    pub hz: f64,
    /// φ, rad.
    pub phase: f64,
}

/// Angular velocity in device axes: a sum of sinusoids per axis.
#[derive(Clone, Copy, Debug)]
pub struct Trajectory {
    /// Components of device x, y, z.
    pub axes: [[Sinusoid; 3]; 3],
}

impl Trajectory {
    /// Hand shake: a slow sway of 0.5–1 rad/s near 1–2 Hz, tremor of 0.2–0.4 rad/s at 4–12 Hz.
    pub fn hand_shake() -> Self {
        let s = |amplitude, hz, phase| Sinusoid { amplitude, hz, phase };
        Self {
            axes: [
                [s(0.8, 1.3, 0.3), s(0.3, 5.1, 1.1), s(0.2, 11.7, 2.0)],
                [s(1.0, 0.9, 1.7), s(0.4, 3.7, 0.2), s(0.25, 9.3, 4.1)],
                [s(0.5, 1.9, 2.6), s(0.2, 7.2, 0.7), s(0.2, 12.0, 5.3)],
            ],
        }
    }

    /// A fast, slow-turning spin: 20 rad/s whose axis turns in the device x-y plane at
    /// 0.05 Hz. Its rate changes direction steadily (|ω × ω′| = A² 2πf) while |ω″| = A(2πf)²
    /// stays tiny, so the commutator term of a Magnus step is ~(2/3)·A/(2πf) ≈ 40 times the
    /// interpolation error (coning, the classic test of attitude integrators).
    pub fn coning() -> Self {
        let s = |amplitude, hz, phase| Sinusoid { amplitude, hz, phase };
        let none = s(0.0, 1.0, 0.0);
        Self {
            axes: [
                [s(20.0, 0.05, 0.0), none, none],
                [s(20.0, 0.05, core::f64::consts::FRAC_PI_2), none, none],
                [none; 3],
            ],
        }
    }

    /// A camera that does not move.
    pub fn still() -> Self {
        let zero = Sinusoid { amplitude: 0.0, hz: 1.0, phase: 0.0 };
        Self { axes: [[zero; 3]; 3] }
    }

    /// ω at `t_s` s after boot, rad/s, device axes.
    pub fn device_rate(&self, t_s: f64) -> Vector3<f64> {
        Vector3::from_fn(|i, _| {
            self.axes[i].iter().map(|c| c.amplitude * (TAU * c.hz * t_s + c.phase).sin()).sum()
        })
    }

    /// An upper bound on |dᵏω/dtᵏ| over all t: per axis Σ A (2πf)ᵏ, then the Euclidean norm
    /// (a rotation `M` keeps it, so it holds in camera axes too).
    pub fn bound(&self, k: i32) -> f64 {
        let axis =
            |a: &[Sinusoid; 3]| a.iter().map(|c| c.amplitude * (TAU * c.hz).powi(k)).sum::<f64>();
        self.axes.iter().map(|a| axis(a).powi(2)).sum::<f64>().sqrt()
    }
}

/// The camera of the measurements (the readout is the frames' skew).
pub fn camera() -> CameraModel {
    let orientation = DeviceToCamera::SensorOrientation { degrees: 90, facing: LensFacing::Back };
    let (w, h) = (WIDTH as u32, HEIGHT as u32);
    CameraModel::from_stream_intrinsics(
        w,
        h,
        INTRINSICS,
        orientation,
        0,
        ReadoutDirection::TopToBottom,
        RowInstant::ExposureStart,
    )
    .expect("the Mi CC9 intrinsics are valid")
}

/// One trajectory sampled at one gyro rate, with the frames it is measured on.
pub struct Scenario {
    /// The continuous motion.
    pub trajectory: Trajectory,
    /// The camera.
    pub camera: CameraModel,
    /// Frames; pairs are consecutive frames.
    pub frames: Vec<Frame>,
    /// The gyro samples.
    pub history: Box<GyroHistory<CAPACITY>>,
    /// Gyro sample spacing, ns.
    pub sample_period_ns: f64,
}

impl Scenario {
    /// `pairs` frame pairs with readout `skew_ns`, and samples of `trajectory` at `rate_hz`
    /// (times rounded to integer ns, rates exact at those times).
    pub fn new(trajectory: Trajectory, rate_hz: f64, pairs: usize, skew_ns: i64) -> Self {
        let frames: Vec<Frame> = (0..=pairs)
            .map(|i| Frame {
                number: i as u64 + 1,
                timestamp_ns: FIRST_FRAME_NS + i as i64 * FRAME_PERIOD_NS,
                exposure_ns: EXPOSURE_NS,
                rolling_shutter_skew_ns: skew_ns,
            })
            .collect();
        let end = frames.last().map_or(FIRST_FRAME_NS, |f| f.timestamp_ns) + skew_ns + MARGIN_NS;
        let start = FIRST_FRAME_NS - MARGIN_NS + GYRO_PHASE_NS;
        let period = 1e9 / rate_hz;
        let mut history =
            Box::new(GyroHistory::new(HistoryConfig::default()).expect("default config is valid"));
        for k in 0.. {
            let t = start + (k as f64 * period).round() as i64;
            if t > end {
                break;
            }
            let w = trajectory.device_rate(t as f64 * 1e-9);
            history
                .push(GyroSample::new(t, [w.x, w.y, w.z]))
                .expect("an in-order, finite sample is accepted");
        }
        assert_eq!(history.stats().dropped_oldest, 0, "the history holds the whole trajectory");
        Self { trajectory, camera: camera(), frames, history, sample_period_ns: period }
    }

    /// Consecutive frame pairs.
    pub fn pairs(&self) -> impl Iterator<Item = (&Frame, &Frame)> {
        self.frames.iter().zip(self.frames.iter().skip(1))
    }

    /// The fine reference of every pair `a` → `b`, each from 3 ms before `a` (room for times
    /// delayed by half a sample) to 1 ms after `b`'s last row. It depends on the trajectory
    /// and the frames, not on the gyro rate.
    pub fn references(&self, step_ns: f64) -> Vec<ReferenceTrack> {
        self.pairs()
            .map(|(a, b)| {
                let to = b.timestamp_ns + b.rolling_shutter_skew_ns + 1_000_000;
                ReferenceTrack::new(
                    self.trajectory,
                    M_BACK_90,
                    a.timestamp_ns - 3_000_000,
                    to,
                    step_ns,
                )
            })
            .collect()
    }
}

/// The orientation `Q(t) = E_1 E_2 ⋯` from the track's origin, by RK4 on
/// `q̇ = ½ q ⊗ (0, ω_cam(t))` at nodes `step_ns` apart; between nodes one RK4 step of the
/// remaining length.
pub struct ReferenceTrack {
    trajectory: Trajectory,
    m: Matrix3<f64>,
    origin_ns: i64,
    step_ns: f64,
    nodes: Vec<Quaternion<f64>>,
}

impl ReferenceTrack {
    /// Integrates from `from_ns` (identity there) to at least `to_ns`.
    pub fn new(
        trajectory: Trajectory,
        m: Matrix3<f64>,
        from_ns: i64,
        to_ns: i64,
        step_ns: f64,
    ) -> Self {
        let steps = ((to_ns - from_ns) as f64 / step_ns).ceil() as usize;
        let mut track = Self {
            trajectory,
            m,
            origin_ns: from_ns,
            step_ns,
            nodes: Vec::with_capacity(steps + 1),
        };
        let (mut q, mut w) = (Quaternion::identity(), track.rate(0.0));
        track.nodes.push(q);
        for j in 0..steps {
            (q, w) = track.rk4(q, w, j as f64 * step_ns, step_ns);
            track.nodes.push(q);
        }
        track
    }

    /// ω_cam as a pure quaternion at `t` ns after the origin.
    fn rate(&self, t: f64) -> Quaternion<f64> {
        Quaternion::from_imag(
            self.m * self.trajectory.device_rate((self.origin_ns as f64 + t) * 1e-9),
        )
    }

    /// One RK4 step of `h_ns` from `q` at `t` ns after the origin (where the rate is `w0`),
    /// renormalised, with the rate at its end.
    fn rk4(
        &self,
        q: Quaternion<f64>,
        w0: Quaternion<f64>,
        t: f64,
        h_ns: f64,
    ) -> (Quaternion<f64>, Quaternion<f64>) {
        let h = h_ns * 1e-9;
        let (w1, w2) = (self.rate(t + 0.5 * h_ns), self.rate(t + h_ns));
        let f = |q: Quaternion<f64>, w: Quaternion<f64>| q * w * 0.5;
        let k1 = f(q, w0);
        let k2 = f(q + k1 * (0.5 * h), w1);
        let k3 = f(q + k2 * (0.5 * h), w1);
        let k4 = f(q + k3 * h, w2);
        ((q + (k1 + k2 * 2.0 + k3 * 2.0 + k4) * (h / 6.0)).normalize(), w2)
    }

    /// Time of readout fraction `u` of `frame`, shifted by `shift_ns`, in ns after the origin.
    pub fn time(&self, frame: &Frame, u: f64, shift_ns: f64) -> f64 {
        (frame.timestamp_ns - self.origin_ns) as f64
            + frame.rolling_shutter_skew_ns as f64 * u
            + shift_ns
    }

    /// `Q(t)` for `t` ns after the origin, inside the track.
    pub fn orientation(&self, t: f64) -> Quaternion<f64> {
        let last = self.nodes.len() - 1;
        assert!(
            t >= 0.0 && t <= last as f64 * self.step_ns,
            "reference queried outside its track at {t} ns"
        );
        let j = ((t / self.step_ns).floor() as usize).min(last);
        let t_j = j as f64 * self.step_ns;
        self.rk4(self.nodes[j], self.rate(t_j), t_j, t - t_j).0
    }

    /// `G = C_b C_aᵀ = (Q_a⁻¹ Q_b)ᵀ` between times `t_a` and `t_b` (ns after the origin).
    pub fn rotation(&self, t_a: f64, t_b: f64) -> Rotation {
        let (qa, qb) = (self.orientation(t_a), self.orientation(t_b));
        UnitQuaternion::new_normalize(qb.conjugate() * qa)
    }

    /// `G` for readout fraction `u` of frames `a` and `b`, both times shifted by `shift_ns`.
    pub fn row(&self, a: &Frame, b: &Frame, u: f64, shift_ns: f64) -> Rotation {
        self.rotation(self.time(a, u, shift_ns), self.time(b, u, shift_ns))
    }
}

/// `K G K⁻¹`.
pub fn homography(g: &Rotation) -> Matrix3<f64> {
    let k = INTRINSICS.matrix();
    k * rotation::to_matrix(g) * k.try_inverse().expect("K is invertible")
}

/// Flow `(H p)_xy / (H p)_z − p` at `(x, y)`.
pub fn flow(h: &Matrix3<f64>, x: f64, y: f64) -> (f64, f64) {
    let q = h * Vector3::new(x, y, 1.0);
    (q.x / q.z - x, q.y / q.z - y)
}

/// `nx × ny` pixel positions spread evenly from corner to corner (corners included: the
/// largest end-point errors of near-identity homography differences lie on the border).
pub fn grid(nx: usize, ny: usize) -> Vec<(f64, f64)> {
    let (w, h) = ((WIDTH - 1) as f64, (HEIGHT - 1) as f64);
    let mut points = Vec::with_capacity(nx * ny);
    for j in 0..ny {
        for i in 0..nx {
            points.push((w * i as f64 / (nx - 1) as f64, h * j as f64 / (ny - 1) as f64));
        }
    }
    points
}

/// Max and mean of a set of errors; a NaN makes the max NaN.
#[derive(Clone, Copy, Debug, Default)]
pub struct Stats {
    /// Largest value (NaN if any was NaN).
    pub max: f64,
    sum: f64,
    n: usize,
}

impl Stats {
    /// Adds one value.
    pub fn add(&mut self, v: f64) {
        if v > self.max || v.is_nan() {
            self.max = v;
        }
        self.sum += v;
        self.n += 1;
    }

    /// Adds every value of `other`.
    pub fn merge(&mut self, other: &Stats) {
        if other.max > self.max || other.max.is_nan() {
            self.max = other.max;
        }
        self.sum += other.sum;
        self.n += other.n;
    }

    /// Mean (0 when empty).
    pub fn mean(&self) -> f64 {
        if self.n == 0 { 0.0 } else { self.sum / self.n as f64 }
    }
}

/// Errors of per-patch homographies against the reference.
#[derive(Clone, Copy, Debug, Default)]
pub struct PatchErrors {
    /// End-point error over the grid, px.
    pub px: Stats,
    /// Rotation angle of `G Gᵣₑ𝒻ᵀ`, rad.
    pub rad: Stats,
}

/// For each case `(integrator, shift_ns)`, compares `PatchHomographies::compute` with that
/// integrator against the reference at the same patch times shifted by `shift_ns`, over every
/// pair of `scenario` (`tracks` from [`Scenario::references`]).
pub fn patch_errors(
    scenario: &Scenario,
    tracks: &[ReferenceTrack],
    cases: &[(Integrator, f64)],
    layout: PatchLayout,
    points: &[(f64, f64)],
) -> Vec<PatchErrors> {
    let mut errors = vec![PatchErrors::default(); cases.len()];
    for ((a, b), track) in scenario.pairs().zip(tracks) {
        for (&(integrator, shift_ns), errors) in cases.iter().zip(&mut errors) {
            let patches = PatchHomographies::compute(
                &scenario.history,
                &scenario.camera,
                integrator,
                layout,
                a,
                b,
            )
            .expect("the history covers every pair");
            for (n, g) in patches.rotations().iter().enumerate() {
                // The stream covers the whole readout, so a patch's readout fraction is its
                // stream fraction.
                let g_ref = track.row(a, b, layout.fraction(n), shift_ns);
                errors.rad.add(rotation::angle(&(g.inverse() * g_ref)));
                let (h, h_ref) = (homography(g), homography(&g_ref));
                for &(x, y) in points {
                    let (u, v) = flow(&h, x, y);
                    let (u_ref, v_ref) = flow(&h_ref, x, y);
                    errors.px.add(distance(u - u_ref, v - v_ref));
                }
            }
        }
    }
    errors
}

/// `√(x² + y²)` (not `hypot`: the differences are far from overflow and this is faster).
#[inline]
pub fn distance(x: f64, y: f64) -> f64 {
    (x * x + y * y).sqrt()
}

/// The gyro field of `a` → `b` at level 0, interleaved `u, v`, rows packed.
pub fn field(
    scenario: &Scenario,
    settings: &FieldSettings,
    a: &Frame,
    b: &Frame,
    dir: FieldDirection,
) -> Vec<f32> {
    let mut out = vec![0.0f32; WIDTH * HEIGHT * 2];
    write_field(
        &scenario.history,
        &scenario.camera,
        settings,
        a,
        b,
        0,
        dir,
        &mut out,
        WIDTH,
        HEIGHT,
        2 * WIDTH,
    )
    .expect("the history covers every pair");
    out
}

/// The per-row field of the reference: row `y` at readout fraction `y / H` (its first line's
/// exposure start, as `FieldMode::PerRow`), f64.
pub fn reference_field(track: &ReferenceTrack, a: &Frame, b: &Frame) -> Vec<f64> {
    let mut out = Vec::with_capacity(WIDTH * HEIGHT * 2);
    for y in 0..HEIGHT {
        let h = homography(&track.row(a, b, y as f64 / HEIGHT as f64, 0.0));
        for x in 0..WIDTH {
            let (u, v) = flow(&h, x as f64, y as f64);
            out.extend([u, v]);
        }
    }
    out
}

/// End-point differences between two interleaved `u, v` fields, px.
pub fn field_difference<A: Copy + Into<f64>, B: Copy + Into<f64>>(a: &[A], b: &[B]) -> Stats {
    let mut stats = Stats::default();
    for (p, q) in a.chunks_exact(2).zip(b.chunks_exact(2)) {
        stats.add(distance(p[0].into() - q[0].into(), p[1].into() - q[1].into()));
    }
    stats
}

/// Bilinear sample of an interleaved `u, v` field at `(x, y)` inside the image.
pub fn bilinear(f: &[f32], x: f64, y: f64) -> (f64, f64) {
    let (x0, y0) = ((x.floor() as usize).min(WIDTH - 2), (y.floor() as usize).min(HEIGHT - 2));
    let (fx, fy) = (x - x0 as f64, y - y0 as f64);
    let at = |i: usize, j: usize, c: usize| f64::from(f[(j * WIDTH + i) * 2 + c]);
    let lerp = |c| {
        let top = at(x0, y0, c) * (1.0 - fx) + at(x0 + 1, y0, c) * fx;
        let bottom = at(x0, y0 + 1, c) * (1.0 - fx) + at(x0 + 1, y0 + 1, c) * fx;
        top * (1.0 - fy) + bottom * fy
    };
    (lerp(0), lerp(1))
}

/// Bounds that follow from the trajectory's derivatives, the frame timing and the camera.
///
/// Notation: Ω, Ω′, Ω″ bound |ω|, |ω′|, |ω″| (`Trajectory::bound`); D is the time between the
/// two instants of a patch (the frame period); T the gyro sample spacing.
///
/// One lemma is used throughout. Two body-rate ODEs `Y′ = Y[ω₁]×`, `Z′ = Z[ω₂]×` from the same
/// start have `W = Y⁻¹Z` with body rate `ω₂ − Wᵀω₁ = (ω₂ − ω₁) + (I − Wᵀ)ω₁`, so its angle θ
/// obeys `θ′ ≤ |ω₂ − ω₁| + θ|ω₁|` and by Grönwall `θ ≤ e^{ΩD} ∫|ω₂ − ω₁|`.
#[derive(Clone, Copy, Debug)]
pub struct Physics {
    /// Ω, rad/s.
    pub rate: f64,
    /// Ω′, rad/s².
    pub accel: f64,
    /// Ω″, rad/s³.
    pub jerk: f64,
    /// D, s.
    pub span: f64,
}

impl Physics {
    /// The bounds of `trajectory` for pairs one frame period apart.
    pub fn of(trajectory: &Trajectory) -> Self {
        Self {
            rate: trajectory.bound(0),
            accel: trajectory.bound(1),
            jerk: trajectory.bound(2),
            span: FRAME_PERIOD_NS as f64 * 1e-9,
        }
    }

    /// The largest rotation between the two instants of a patch: ∫|ω| ≤ ΩD.
    pub fn pair_angle(&self) -> f64 {
        self.rate * self.span
    }

    /// Angle error of `Exact(Linear)` with sample spacing `t` s.
    ///
    /// The linear interpolant L of ω between samples differs from ω by at most `T²/8 · Ω″`
    /// everywhere (the interpolation remainder), so the lemma gives
    /// `e^{ΩD} · D T²/8 · Ω″`. The code integrates L with the fourth-order Magnus step
    /// `α₁ − [α₁, α₂]/12` (α₁ = h ω(mid), α₂ = h² ω′); for a linear rate the sixth-order
    /// expansion adds only `[α₂,[α₁,α₂]]/240` and `[α₁,[α₁,[α₁,α₂]]]/720` (Blanes, Casas,
    /// Oteo, Ros 2009, Magnus integrators with α₃ = 0), ≤ h⁵(Ω′²Ω/240 + Ω³Ω′/720) per step.
    /// A step's local error changes the product's angle by at most its own size
    /// (bi-invariance), so over the D/T + 2 steps of a pair it adds
    /// `(D + 2T) T⁴ (Ω′²Ω/240 + Ω³Ω′/720)`, doubled for the O(h⁷) tail (hΩ < 0.15 here).
    pub fn linear_bound(&self, t: f64) -> f64 {
        let interpolation = self.pair_angle().exp() * self.span * t * t / 8.0 * self.jerk;
        let (w, dw) = (self.rate, self.accel);
        let magnus = 2.0
            * (self.span + 2.0 * t)
            * t.powi(4)
            * (dw * dw * w / 240.0 + w.powi(3) * dw / 720.0);
        interpolation + magnus
    }

    /// Angle between `Exact(ZeroOrderHold)` and the reference delayed by `T/2` (both instants
    /// `T/2` earlier), with sample spacing `t` s.
    ///
    /// The held rate z(t) = ω(t_k) and the delayed rate ω(t − T/2) have equal integrals over a
    /// whole interval up to the midpoint remainder `T³/24 · Ω″`; a partial interval cut at a
    /// fraction α leaves `ω′ T² α(1 − α)/2 ≤ Ω′T²/8` plus `Ω″T³/24`. So for every end point
    /// the integral of the difference is below
    /// `E₁ = Ω′T²/4 + D T² Ω″/24 + Ω″T³/12` (two ends and the interior).
    /// The second Magnus term (½∬ of cross products) then differs by at most `1.5 D Ω E₁`
    /// (each of its two halves pairs a cumulative difference ≤ E₁ or ≤ 2E₁ with a rate ≤ Ω),
    /// and the higher terms, nested commutators of k rates one of which is the pointwise
    /// difference ≤ Ω′T/2, by `Σ_{k≥3} (DΩ)^{k−1} · DΩ′T/2`. Turning the difference of
    /// rotation vectors into the angle of the quotient costs a factor `1 + DΩ` (the first BCH
    /// correction).
    pub fn zoh_delay_bound(&self, t: f64) -> f64 {
        let d_omega = self.pair_angle();
        let e1 = self.accel * t * t / 4.0
            + self.span * t * t * self.jerk / 24.0
            + self.jerk * t.powi(3) / 12.0;
        let higher = d_omega * d_omega / (1.0 - d_omega) * self.span * self.accel * t / 2.0;
        (1.0 + d_omega) * (e1 * (1.0 + 1.5 * d_omega) + higher)
    }

    /// px of end-point error per rad of rotation error, anywhere on the image.
    ///
    /// A small rotation δ moves the normalised image point m by `J δ` with
    /// `J Jᵀ = (1 + |m|²)(I + m mᵀ)`, so by at most `(1 + |m|²)|δ|`; K's 2×2 block scales that
    /// by at most `max(fx, fy) + |s|`. The output point lies at most the pair's rotation
    /// further from the optical axis than the farthest corner: `|m| ≤ tan(atan(r) + θ)`. A 1%
    /// allowance covers the second order in δ (|δ| < 10⁻², |m| < 1.1).
    pub fn px_per_rad(&self) -> f64 {
        let k = INTRINSICS;
        let m = self.output_radius();
        1.01 * (k.fx.max(k.fy) + k.skew.abs()) * (1.0 + m * m)
    }

    /// Largest normalised radius |m| of a pixel's image under a pair's rotation:
    /// `tan(atan(r) + θ)` with r the farthest corner's.
    pub fn output_radius(&self) -> f64 {
        let k = INTRINSICS;
        let (w, h) = ((WIDTH - 1) as f64, (HEIGHT - 1) as f64);
        let r = [(0.0, 0.0), (w, 0.0), (0.0, h), (w, h)]
            .into_iter()
            .map(|(x, y)| {
                let my = (y - k.cy) / k.fy;
                ((x - k.cx - k.skew * my) / k.fx).hypot(my)
            })
            .fold(0.0, f64::max);
        (r.atan() + self.pair_angle()).tan()
    }

    /// Bound on the body rate ρ of `G(s) = C(t_b + s) C(t_a + s)ᵀ` as both instants move
    /// together: `ρ = ω_a − Gᵀω_b`, so `|ρ| ≤ |ω_a − ω_b| + θ|ω_b| ≤ min(2Ω, DΩ′) + ΩDΩ`.
    pub fn row_rate(&self) -> f64 {
        (2.0 * self.rate).min(self.span * self.accel) + self.pair_angle() * self.rate
    }

    /// Bound on |ρ′| = |ω_a′ − (Gᵀ)′ω_b − Gᵀω_b′| ≤ 2Ω′ + |ρ|Ω.
    pub fn row_rate_change(&self) -> f64 {
        2.0 * self.accel + self.row_rate() * self.rate
    }

    /// Angle between `FieldMode::Banded` and per-row rotations: a row takes its band's
    /// rotation, taken `Δt` away from the row's own time, and `G` turns at most at |ρ|.
    pub fn banded_bound(&self, layout: &PatchLayout, skew_s: f64) -> f64 {
        let p = layout.count();
        let band_rows = HEIGHT / p;
        let dt = (0..HEIGHT)
            .map(|i| {
                let band = (i / band_rows).min(p - 1);
                (i as f64 / HEIGHT as f64 - layout.fraction(band)).abs() * skew_s
            })
            .fold(0.0, f64::max);
        dt * self.row_rate()
    }

    /// Angle between `FieldMode::Slerp` and per-row rotations.
    ///
    /// SLERP is linear interpolation (or extrapolation) of `X(s) = log(G₀⁻¹ G(s))` between
    /// anchors `h = skew/P` apart, so at band coordinate σ it errs by `|σ(σ − 1)|/2 · h² ·
    /// sup|X″|`. With `X′ = dexp⁻¹_X(ρ)`, `|X″| ≤ |ρ′|(1 + |X|) + |X||ρ|²`, `|X| ≤ 2h|ρ|`, and
    /// the angle of the quotient costs another `1 + |X|`.
    pub fn slerp_bound(&self, layout: &PatchLayout, skew_s: f64) -> f64 {
        let p = layout.count();
        let offset = layout.fraction(0) * p as f64;
        let c = (0..HEIGHT)
            .map(|i| {
                let s = i as f64 / HEIGHT as f64 * p as f64 - offset;
                let sigma = s - s.floor().clamp(0.0, (p - 2) as f64);
                (sigma * (sigma - 1.0)).abs() / 2.0
            })
            .fold(0.0, f64::max);
        let h = skew_s / p as f64;
        let x = 2.0 * h * self.row_rate();
        c * h * h * (self.row_rate_change() * (1.0 + x) + x * self.row_rate().powi(2)) * (1.0 + x)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use gyrofuse_core::{FieldMode, PatchAnchor, RateModel};

    const LINEAR: Integrator = Integrator::Exact(RateModel::Linear);
    const ZOH: Integrator = Integrator::Exact(RateModel::ZeroOrderHold);
    /// Pairs per test: enough to meet the samples at many phases, few enough for a debug run.
    const PAIRS: usize = 12;
    /// The tests' RK4 step: coarser than the example's for a fast debug run, and checked to
    /// converge as well by `the_reference_converges` (the example prints 80 µs → 40 µs as
    /// 3e-15 rad).
    const STEP_NS: f64 = 40_000.0;

    fn layout(anchor: PatchAnchor) -> PatchLayout {
        PatchLayout::new(14, anchor).expect("14 patches are allowed")
    }

    fn settings(integrator: Integrator, mode: FieldMode, anchor: PatchAnchor) -> FieldSettings {
        FieldSettings { integrator, layout: layout(anchor), mode, ..FieldSettings::default() }
    }

    #[test]
    fn the_camera_uses_the_reference_axis_map() {
        assert_eq!(*camera().device_to_camera(), M_BACK_90);
    }

    /// The convergence requirement: halving the RK4 step moves no patch rotation by 1e-12 rad
    /// or more. To first order RK4 is Simpson's rule on the rate, with error h⁴ D |ω⁗| / 2880 ≈
    /// 6e-16 rad at 40 µs (|ω⁗| ≤ 1e7 rad/s⁵ here), and rounding over ~2000 steps stays near
    /// 1e-13 at worst.
    #[test]
    fn the_reference_converges() {
        for trajectory in [Trajectory::hand_shake(), Trajectory::coning()] {
            let scenario = Scenario::new(trajectory, 1000.0, 3, SKEW_NS);
            let (coarse, fine) = (scenario.references(STEP_NS), scenario.references(STEP_NS / 2.0));
            let mut change: f64 = 0.0;
            for (((a, b), coarse), fine) in scenario.pairs().zip(&coarse).zip(&fine) {
                for n in 0..14 {
                    let u = n as f64 / 14.0;
                    let (g0, g1) = (coarse.row(a, b, u, 0.0), fine.row(a, b, u, 0.0));
                    change = change.max(rotation::angle(&(g0.inverse() * g1)));
                }
            }
            assert!(change < 1e-12, "halving the reference step changes it by {change:e} rad");
        }
    }

    /// With zero rates every rotation is exactly the identity (exp(0) = 1, products of 1 are
    /// 1), so the field is `K K⁻¹ p − p`: zero up to the rounding of `K K⁻¹`. Its diagonal is
    /// 1 within a few ulp and its translation column 0 within a few ulp of cx, cy, so with
    /// at most 8 roundings per term |u|, |v| ≤ 8ε(W + H + |cx| + |cy|) ≈ 3.8e-12 px.
    #[test]
    fn zero_rates_give_a_zero_field() {
        let scenario = Scenario::new(Trajectory::still(), 412.0, 1, SKEW_NS);
        let (a, b) = (&scenario.frames[0], &scenario.frames[1]);
        let bound = 8.0
            * f64::EPSILON
            * ((WIDTH + HEIGHT) as f64 + INTRINSICS.cx.abs() + INTRINSICS.cy.abs());
        for integrator in [Integrator::Official, ZOH, LINEAR] {
            for mode in [FieldMode::Banded, FieldMode::Slerp, FieldMode::PerRow] {
                for dir in [
                    FieldDirection::Forward,
                    FieldDirection::Backward,
                    FieldDirection::NegatedForward,
                ] {
                    let f = field(
                        &scenario,
                        &settings(integrator, mode, PatchAnchor::BandStart),
                        a,
                        b,
                        dir,
                    );
                    let worst = f.iter().fold(0.0f32, |m, v| m.max(v.abs()));
                    assert!(
                        f64::from(worst) <= bound,
                        "{integrator:?} {mode:?} {dir:?}: |field| up to {worst:e} px"
                    );
                }
            }
        }
    }

    /// ZOH pieces of `[t_a, t_b]` (ns after the history's first sample): each held rate of
    /// sample k, in camera axes, times the part of `[t_k, t_{k+1}]` inside the interval.
    fn zoh_pieces(scenario: &Scenario, t_a: f64, t_b: f64) -> Vec<Vector3<f64>> {
        let origin = scenario.history.oldest().expect("samples").t_ns;
        let samples: Vec<_> =
            scenario.history.iter().map(|s| ((s.t_ns - origin) as f64, s.rate)).collect();
        let mut pieces = Vec::new();
        for w in samples.windows(2) {
            let (lo, hi) = (w[0].0.max(t_a), w[1].0.min(t_b));
            if hi > lo {
                let r = w[0].1;
                pieces.push(M_BACK_90 * Vector3::new(r[0], r[1], r[2]) * ((hi - lo) * 1e-9));
            }
        }
        pieces
    }

    /// REFERENCE §2, factor for factor: `Official` is `E_1ᵀ ⋯ E_nᵀ` and `Exact(ZOH)` is
    /// `(E_1 ⋯ E_n)ᵀ` with `E = exp([M ω dt]×)` over the held pieces. Both sides round each of
    /// ~20 products to a few ulp and the core also cancels a shared prefix of up to ~20 more:
    /// 1e-12 rad is over 100 times that.
    #[test]
    fn official_and_exact_zoh_are_the_documented_products() {
        let scenario = Scenario::new(Trajectory::hand_shake(), 412.0, 3, SKEW_NS);
        let origin = scenario.history.oldest().expect("samples").t_ns;
        let layout = PatchLayout::new(14, PatchAnchor::BandStart).expect("14 patches are valid");
        for (a, b) in scenario.pairs() {
            let official = PatchHomographies::compute(
                &scenario.history,
                &scenario.camera,
                Integrator::Official,
                layout,
                a,
                b,
            )
            .expect("covered");
            let zoh =
                PatchHomographies::compute(&scenario.history, &scenario.camera, ZOH, layout, a, b)
                    .expect("covered");
            for n in 0..layout.count() {
                let at = |f: &Frame| {
                    (f.timestamp_ns - origin) as f64 + SKEW_NS as f64 * layout.fraction(n)
                };
                let factors: Vec<Rotation> = zoh_pieces(&scenario, at(a), at(b))
                    .into_iter()
                    .map(rotation::from_rotation_vector)
                    .collect();
                let forward = factors.iter().fold(Rotation::identity(), |q, e| q * e);
                let transposed = factors.iter().fold(Rotation::identity(), |q, e| q * e.inverse());
                let official_err =
                    rotation::angle(&(official.rotations()[n].inverse() * transposed));
                let zoh_err = rotation::angle(&(zoh.rotations()[n].inverse() * forward.inverse()));
                assert!(
                    official_err < 1e-12,
                    "pair {} patch {n}: Official off by {official_err:e} rad",
                    a.number
                );
                assert!(
                    zoh_err < 1e-12,
                    "pair {} patch {n}: Exact(ZOH) off by {zoh_err:e} rad",
                    a.number
                );
            }
        }
    }

    /// `Exact(Linear)` stays inside its interpolation bound at every rate (angle and px), and
    /// at 1 kHz it is at least ten times better than ZOH. The factor ten is not fitted: ZOH's
    /// error is the half-sample delay, `T/2 · |ω(t_b) − ω(t_a)|` ≈ 0.5 ms · 1 rad/s ≈ 5e-4
    /// rad on this trajectory (checked by the next test), against a linear bound of
    /// `D T² Ω″/8` ≈ 1.1e-5 rad.
    #[test]
    fn exact_linear_is_within_its_interpolation_bound_and_well_below_zoh() {
        let physics = Physics::of(&Trajectory::hand_shake());
        let points = grid(9, 7);
        let mut tracks = None;
        for rate in GYRO_RATES_HZ {
            let scenario = Scenario::new(Trajectory::hand_shake(), rate, PAIRS, SKEW_NS);
            let tracks = tracks.get_or_insert_with(|| scenario.references(STEP_NS));
            let bound = physics.linear_bound(scenario.sample_period_ns * 1e-9);
            let cases = [(LINEAR, 0.0), (ZOH, 0.0)];
            let [linear, zoh] = patch_errors(
                &scenario,
                tracks,
                &cases,
                PatchLayout::new(14, PatchAnchor::BandStart).expect("14 patches are valid"),
                &points,
            )[..] else {
                unreachable!("one result per case")
            };
            assert!(
                linear.rad.max <= bound,
                "{rate} Hz: {:e} rad > bound {bound:e}",
                linear.rad.max
            );
            let px_bound = bound * physics.px_per_rad();
            assert!(
                linear.px.max <= px_bound,
                "{rate} Hz: {:e} px > bound {px_bound:e}",
                linear.px.max
            );
            if rate == 1000.0 {
                assert!(
                    10.0 * linear.rad.max <= zoh.rad.mean(),
                    "1 kHz: linear {:e} rad is not well below ZOH {:e} rad",
                    linear.rad.max,
                    zoh.rad.mean()
                );
            }
        }
    }

    /// The commutator term of the Magnus step has the right sign and size: on the coning
    /// trajectory it sums to D h²/12 · A² 2πf ≈ 8.7e-6 rad per pair at 200 Hz (2/3 · A/(2πf)
    /// ≈ 40 times the interpolation error), so dropping it or flipping its sign breaks
    /// `Physics::linear_bound`, which is 7.6e-7 rad there.
    #[test]
    fn exact_linear_handles_coning() {
        let trajectory = Trajectory::coning();
        let physics = Physics::of(&trajectory);
        let scenario = Scenario::new(trajectory, 200.0, 4, SKEW_NS);
        let bound = physics.linear_bound(scenario.sample_period_ns * 1e-9);
        let tracks = scenario.references(STEP_NS);
        let linear = patch_errors(
            &scenario,
            &tracks,
            &[(LINEAR, 0.0)],
            PatchLayout::new(14, PatchAnchor::BandStart).expect("14 patches are valid"),
            &[],
        )[0];
        assert!(linear.rad.max <= bound, "coning: {:e} rad > bound {bound:e}", linear.rad.max);
    }

    /// ZOH holds each rate forward, so it integrates the rate of about half a sample earlier:
    /// `Exact(ZOH)` matches the reference delayed by T/2 within `Physics::zoh_delay_bound`.
    #[test]
    fn exact_zoh_is_the_reference_delayed_by_half_a_sample() {
        let physics = Physics::of(&Trajectory::hand_shake());
        let mut tracks = None;
        for rate in GYRO_RATES_HZ {
            let scenario = Scenario::new(Trajectory::hand_shake(), rate, PAIRS, SKEW_NS);
            let tracks = tracks.get_or_insert_with(|| scenario.references(STEP_NS));
            let t = scenario.sample_period_ns;
            let bound = physics.zoh_delay_bound(t * 1e-9);
            let delayed = patch_errors(
                &scenario,
                tracks,
                &[(ZOH, -0.5 * t)],
                PatchLayout::new(14, PatchAnchor::BandStart).expect("14 patches are valid"),
                &[],
            )[0];
            assert!(
                delayed.rad.max <= bound,
                "{rate} Hz: {:e} rad > bound {bound:e}",
                delayed.rad.max
            );
        }
    }

    /// Against `PerRow` (same integrator), `Slerp` stays within its interpolation bound and
    /// `Banded` within its step bound, and SLERP is the closer of the two for both anchors:
    /// the band's step is first order in the band's duration, SLERP's error second order,
    /// with h|ρ′|/|ρ| ≈ 2.4 ms · 109 / 1.9 ≈ 0.14 on this trajectory. Each bound adds the two
    /// fields' f32 rounding and 4 × the integrator bound (the rotations interpolated and
    /// compared carry it).
    #[test]
    fn slerp_is_closer_to_per_row_than_banded() {
        let physics = Physics::of(&Trajectory::hand_shake());
        let scenario = Scenario::new(Trajectory::hand_shake(), 1000.0, 4, SKEW_NS);
        let skew_s = SKEW_NS as f64 * 1e-9;
        let slack = 4.0 * physics.linear_bound(1e-3);
        let fwd = FieldDirection::Forward;
        for anchor in [PatchAnchor::BandStart, PatchAnchor::BandCenter] {
            let (mut banded, mut slerp) = (Stats::default(), Stats::default());
            for (a, b) in scenario.pairs() {
                let per_row =
                    field(&scenario, &settings(LINEAR, FieldMode::PerRow, anchor), a, b, fwd);
                let band =
                    field(&scenario, &settings(LINEAR, FieldMode::Banded, anchor), a, b, fwd);
                let sl = field(&scenario, &settings(LINEAR, FieldMode::Slerp, anchor), a, b, fwd);
                banded.merge(&field_difference(&band, &per_row));
                slerp.merge(&field_difference(&sl, &per_row));
            }
            let l = layout(anchor);
            let px = physics.px_per_rad();
            let band_bound = (physics.banded_bound(&l, skew_s) + slack) * px + 2.0 * F32_FIELD_PX;
            let slerp_bound = (physics.slerp_bound(&l, skew_s) + slack) * px + 2.0 * F32_FIELD_PX;
            assert!(
                banded.max <= band_bound,
                "{anchor:?}: banded {} px > bound {band_bound}",
                banded.max
            );
            assert!(
                slerp.max <= slerp_bound,
                "{anchor:?}: slerp {} px > bound {slerp_bound}",
                slerp.max
            );
            assert!(
                slerp.max < banded.max,
                "{anchor:?}: slerp max {} ≥ banded max {}",
                slerp.max,
                banded.max
            );
            assert!(slerp.mean() < banded.mean(), "{anchor:?}: slerp mean ≥ banded mean");
        }
    }

    /// Where a row's stream fraction is exactly a patch anchor (`y P / H − offset` an integer:
    /// rows 0 and 300 at the band starts, 150 at the band centres for 14 patches of 600 rows),
    /// SLERP returns the patch rotation itself (`exp(0)` is exactly 1) and the patch was
    /// integrated to the very same time by the same sample steps, so the rows are bit-equal.
    /// Those rows also lie in the band of that very patch (⌊y / ⌊600/14⌋⌋ = 0, 7 and 3), so
    /// the banded rows are bit-equal too: this pins the authors' band → patch assignment.
    #[test]
    fn slerp_and_banded_equal_per_row_at_anchor_rows() {
        let scenario = Scenario::new(Trajectory::hand_shake(), 412.0, 2, SKEW_NS);
        let fwd = FieldDirection::Forward;
        for (anchor, rows) in
            [(PatchAnchor::BandStart, &[0usize, 300][..]), (PatchAnchor::BandCenter, &[150][..])]
        {
            for (a, b) in scenario.pairs() {
                for integrator in [Integrator::Official, ZOH, LINEAR] {
                    let per_row = field(
                        &scenario,
                        &settings(integrator, FieldMode::PerRow, anchor),
                        a,
                        b,
                        fwd,
                    );
                    let slerp = field(
                        &scenario,
                        &settings(integrator, FieldMode::Slerp, anchor),
                        a,
                        b,
                        fwd,
                    );
                    let banded = field(
                        &scenario,
                        &settings(integrator, FieldMode::Banded, anchor),
                        a,
                        b,
                        fwd,
                    );
                    for &y in rows {
                        let row = y * WIDTH * 2..(y + 1) * WIDTH * 2;
                        assert_eq!(
                            per_row[row.clone()],
                            slerp[row.clone()],
                            "{anchor:?} {integrator:?} slerp row {y}"
                        );
                        assert_eq!(
                            per_row[row.clone()],
                            banded[row],
                            "{anchor:?} {integrator:?} banded row {y}"
                        );
                    }
                }
            }
        }
    }

    /// With a global shutter every row has the same `H`, and the backward field is `H⁻¹`'s:
    /// stepping forward and then backward (bilinear between pixels) must come home. To first
    /// order in θ the second derivatives of a rotation's flow are those of `J δ` above, ≤ 2θ/f
    /// per component in px⁻¹; allowing a factor `1 + |m|²` for the higher orders, bilinear
    /// interpolation errs by ≤ (|f_xx| + |f_yy|)/8 per component, √2 that for the vector:
    /// θ(1 + |m|²)√2/(4f) ≈ 1e-4 px. The f32 rounding of the two fields adds 2 · `F32_FIELD_PX`.
    /// The same round trip with the negated forward field (the authors' approximation) must
    /// not come home within that bound.
    #[test]
    fn forward_then_backward_comes_home_with_a_global_shutter() {
        let physics = Physics::of(&Trajectory::hand_shake());
        let scenario = Scenario::new(Trajectory::hand_shake(), 1000.0, 3, 0);
        let s = settings(LINEAR, FieldMode::Slerp, PatchAnchor::BandStart);
        let m2 = physics.output_radius().powi(2);
        let f = INTRINSICS.fx.min(INTRINSICS.fy);
        let bound =
            physics.pair_angle() * (1.0 + m2) * 2f64.sqrt() / (4.0 * f) + 2.0 * F32_FIELD_PX;
        for (a, b) in scenario.pairs() {
            let forward = field(&scenario, &s, a, b, FieldDirection::Forward);
            let (mut exact, mut negated) = (Stats::default(), Stats::default());
            for dir in [FieldDirection::Backward, FieldDirection::NegatedForward] {
                let backward = field(&scenario, &s, a, b, dir);
                for (x, y) in (0..HEIGHT)
                    .step_by(15)
                    .flat_map(|y| (0..WIDTH).step_by(20).map(move |x| (x, y)))
                {
                    let i = (y * WIDTH + x) * 2;
                    let (x, y) = (x as f64, y as f64);
                    let (u, v) = (f64::from(forward[i]), f64::from(forward[i + 1]));
                    let (qx, qy) = (x + u, y + v);
                    if !(0.0..=(WIDTH - 1) as f64).contains(&qx)
                        || !(0.0..=(HEIGHT - 1) as f64).contains(&qy)
                    {
                        continue;
                    }
                    let (bu, bv) = bilinear(&backward, qx, qy);
                    let stats =
                        if dir == FieldDirection::Backward { &mut exact } else { &mut negated };
                    stats.add((u + bu).hypot(v + bv));
                }
            }
            assert!(
                exact.max <= bound,
                "pair {}: round trip {} px > bound {bound}",
                a.number,
                exact.max
            );
            assert!(negated.max > bound, "pair {}: the negated forward field came home", a.number);
        }
    }
}
