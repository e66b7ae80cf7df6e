//! The run cache of `hydroring report` (docs/interface.md, "Run cache"): a run whose inputs are
//! unchanged is read back instead of recomputed, bit for bit.
//!
//! - Key: the binary's build (a hash of the running executable's bytes) and the run's
//!   [`RunSpec::fingerprint`] (ring, initial state, model and its parameters, method and its
//!   parameters, variant, mapping, `t_end`, samples: everything that determines its numbers).
//!   Any change to an input or to the binary gives a different key, so exactly the affected
//!   runs are recomputed.
//! - Entry: one file per run, `KEY.run`, holding the build hash, the whole fingerprint (compared
//!   on reading, so a collision of the 64-bit file name never returns another run), the payload
//!   length, its checksum, then the payload: the driver's [`RunOutput`] (every sample, drift,
//!   statistics), the truncation order and, for a run with a `[gait]`, its [`GaitRun`] (the work
//!   at every sample and the swimming measures), as raw little-endian numbers
//!   (`f64::to_le_bytes`: exact). `summary.json` is rebuilt from them ([`summarise`]).
//! - Trust: an entry that is truncated, corrupt, from another build or for another fingerprint
//!   is ignored and recomputed (and overwritten); entries are written to a temporary file and
//!   renamed, so a reader never sees half of one.
//! - Statistics are those of the run that computed the entry (its `wall_seconds` included).

use super::run::gait::{GaitRun, GaitSummary};
use super::run::{summarise, RunResult, RunSpec};
use crate::dynamics::{Invariants, Observation, RingObservation};
use crate::integrators::{Drift, RunOutput, Sample, Stats};
use std::hash::Hasher;
use std::path::{Path, PathBuf};

/// First bytes of every entry (the format's version).
const MAGIC: &[u8; 24] = b"hydroring run cache v3\n\0";

/// Default location, relative to the working directory (outside the committed `reports/`).
pub const DEFAULT_DIR: &str = "target/hydroring-cache";

/// A directory of cached runs for one build of the binary.
#[derive(Debug, Clone)]
pub struct RunCache {
    dir: PathBuf,
    build: u64,
}

/// 64-bit SipHash of `bytes` (the standard library's, with its fixed keys; a new compiler
/// gives a new build hash anyway): file names and checksums.
fn hash(bytes: &[u8]) -> u64 {
    let mut h = std::hash::DefaultHasher::new();
    h.write(bytes);
    h.finish()
}

impl RunCache {
    /// The cache in `dir` for the running executable (`None` when the executable cannot be
    /// read: then nothing is cached).
    pub fn open(dir: impl AsRef<Path>) -> Option<RunCache> {
        let exe = std::fs::read(std::env::current_exe().ok()?).ok()?;
        Some(RunCache {
            dir: dir.as_ref().to_path_buf(),
            build: hash(&exe),
        })
    }

    fn path(&self, fp: &str) -> PathBuf {
        let mut key = self.build.to_le_bytes().to_vec();
        key.extend_from_slice(fp.as_bytes());
        self.dir.join(format!("{:016x}.run", hash(&key)))
    }

    /// The cached result of `spec`, if a valid entry exists (a run with a gait gets its
    /// [`GaitRun`] back, and `summary.gait` from it, exactly as computed).
    pub fn get(&self, spec: &RunSpec) -> Option<RunResult> {
        let fp = spec.fingerprint();
        let bytes = std::fs::read(self.path(&fp)).ok()?;
        let payload = self.check(&bytes, &fp)?;
        let mut r = Reader(payload);
        let output = r.output()?;
        let order = r.opt_usize()?;
        let gait = match r.flag()? {
            true => Some(r.gait()?),
            false => None,
        };
        if !r.0.is_empty() || gait.is_some() != spec.scenario.gait.is_some() {
            return None;
        }
        let mut summary = summarise(spec, &output, order);
        summary.gait = gait.as_ref().map(|g| g.summary.clone());
        Some(RunResult {
            spec: spec.clone(),
            output,
            summary,
            gait,
        })
    }

    /// The payload of `bytes` if its header matches this build and `fp` and its checksum holds.
    fn check<'a>(&self, bytes: &'a [u8], fp: &str) -> Option<&'a [u8]> {
        let mut r = Reader(bytes.strip_prefix(MAGIC.as_slice())?);
        (r.u64()? == self.build).then_some(())?;
        (r.bytes()? == fp.as_bytes()).then_some(())?;
        let sum = r.u64()?;
        let payload = r.bytes()?;
        (r.0.is_empty() && hash(payload) == sum).then_some(payload)
    }

    /// Store `result` (of `spec`); a failure to write only means the run is not cached.
    pub fn put(&self, spec: &RunSpec, result: &RunResult) {
        let fp = spec.fingerprint();
        let mut payload = Writer::default();
        payload.output(&result.output);
        payload.opt_usize(result.summary.order);
        payload.u64(result.gait.is_some() as u64);
        if let Some(g) = &result.gait {
            payload.gait(g);
        }
        let mut w = Writer(MAGIC.to_vec());
        w.u64(self.build);
        w.bytes(fp.as_bytes());
        w.u64(hash(&payload.0));
        w.bytes(&payload.0);
        let path = self.path(&fp);
        // Unique per process and call: two writers of one entry never share a temporary file.
        static WRITES: std::sync::atomic::AtomicUsize = std::sync::atomic::AtomicUsize::new(0);
        let n = WRITES.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
        let tmp = path.with_extension(format!("tmp{}-{n}", std::process::id()));
        let written = std::fs::create_dir_all(&self.dir)
            .and_then(|_| std::fs::write(&tmp, &w.0))
            .and_then(|_| std::fs::rename(&tmp, &path));
        if written.is_err() {
            let _ = std::fs::remove_file(&tmp);
        }
    }
}

/// Little-endian encoding of the payload.
#[derive(Default)]
struct Writer(Vec<u8>);

impl Writer {
    fn u64(&mut self, x: u64) {
        self.0.extend_from_slice(&x.to_le_bytes());
    }

    fn f64(&mut self, x: f64) {
        self.u64(x.to_bits());
    }

    fn opt_f64(&mut self, x: Option<f64>) {
        self.u64(x.is_some() as u64);
        self.f64(x.unwrap_or(0.0));
    }

    fn opt_usize(&mut self, x: Option<usize>) {
        self.u64(x.is_some() as u64);
        self.u64(x.unwrap_or(0) as u64);
    }

    fn bytes(&mut self, b: &[u8]) {
        self.u64(b.len() as u64);
        self.0.extend_from_slice(b);
    }

    fn f64s(&mut self, v: &[f64]) {
        self.u64(v.len() as u64);
        v.iter().for_each(|&x| self.f64(x));
    }

    fn invariants(&mut self, i: &Invariants) {
        self.f64(i.energy);
        self.f64(i.h);
        self.opt_f64(i.px);
        self.opt_f64(i.py);
    }

    fn observation(&mut self, o: &Observation) {
        self.f64s(&o.q);
        self.f64s(&o.qdot);
        self.f64s(&o.p);
        self.invariants(&o.total);
        self.invariants(&o.body);
        self.f64s(&o.centre_of_mass);
        self.f64s(&o.ring_centre);
        self.u64(o.rings.len() as u64);
        for r in &o.rings {
            self.f64s(&r.q);
            self.f64s(&r.qdot);
            self.f64s(&r.p);
            self.f64(r.energy);
            self.invariants(&r.body);
            self.f64s(&r.centre_of_mass);
            self.f64s(&r.ring_centre);
        }
    }

    fn opt_pair(&mut self, x: Option<[f64; 2]>) {
        self.u64(x.is_some() as u64);
        self.f64s(&x.unwrap_or([0.0; 2]));
    }

    fn gait(&mut self, g: &GaitRun) {
        self.f64s(&g.work);
        let s = &g.summary;
        self.f64(s.period);
        self.u64(s.cycles as u64);
        self.opt_pair(s.displacement_per_cycle);
        self.opt_pair(s.ring_displacement_per_cycle);
        for x in [
            s.rotation_per_cycle,
            s.work_per_cycle,
            s.positive_work_per_cycle,
            s.efficiency,
        ] {
            self.opt_f64(x);
        }
        self.f64(s.energy_balance_error);
    }

    fn output(&mut self, out: &RunOutput) {
        self.u64(out.samples.len() as u64);
        for s in &out.samples {
            self.f64(s.t);
            self.observation(&s.obs);
        }
        self.observation(&out.initial);
        self.observation(&out.last);
        self.f64s(&out.final_state);
        let d = &out.drift;
        self.f64s(&[d.energy, d.h, d.energy_rel]);
        self.opt_f64(d.px);
        self.opt_f64(d.py);
        let s = &out.stats;
        for n in [s.steps, s.rejected, s.rhs_evals, s.newton_iterations] {
            self.u64(n as u64);
        }
        self.f64(s.wall_seconds);
        self.opt_f64(s.dt_min);
        self.opt_f64(s.dt_max);
    }
}

/// Decoding of [`Writer`]'s payload; `None` on any inconsistency.
struct Reader<'a>(&'a [u8]);

impl<'a> Reader<'a> {
    fn u64(&mut self) -> Option<u64> {
        let (head, rest) = self.0.split_first_chunk::<8>()?;
        self.0 = rest;
        Some(u64::from_le_bytes(*head))
    }

    fn usize(&mut self) -> Option<usize> {
        usize::try_from(self.u64()?).ok()
    }

    fn f64(&mut self) -> Option<f64> {
        Some(f64::from_bits(self.u64()?))
    }

    fn flag(&mut self) -> Option<bool> {
        match self.u64()? {
            0 => Some(false),
            1 => Some(true),
            _ => None,
        }
    }

    fn opt_f64(&mut self) -> Option<Option<f64>> {
        let some = self.flag()?;
        let x = self.f64()?;
        Some(some.then_some(x))
    }

    fn opt_usize(&mut self) -> Option<Option<usize>> {
        let some = self.flag()?;
        let x = self.usize()?;
        Some(some.then_some(x))
    }

    fn bytes(&mut self) -> Option<&'a [u8]> {
        let n = self.usize()?;
        (n <= self.0.len()).then_some(())?;
        let (head, rest) = self.0.split_at(n);
        self.0 = rest;
        Some(head)
    }

    fn f64s(&mut self) -> Option<Vec<f64>> {
        self.list(Self::f64)
    }

    fn pair(&mut self) -> Option<[f64; 2]> {
        self.f64s()?.try_into().ok()
    }

    fn opt_pair(&mut self) -> Option<Option<[f64; 2]>> {
        let some = self.flag()?;
        let x = self.pair()?;
        Some(some.then_some(x))
    }

    fn gait(&mut self) -> Option<GaitRun> {
        let work = self.f64s()?;
        let summary = GaitSummary {
            period: self.f64()?,
            cycles: self.usize()?,
            displacement_per_cycle: self.opt_pair()?,
            ring_displacement_per_cycle: self.opt_pair()?,
            rotation_per_cycle: self.opt_f64()?,
            work_per_cycle: self.opt_f64()?,
            positive_work_per_cycle: self.opt_f64()?,
            efficiency: self.opt_f64()?,
            energy_balance_error: self.f64()?,
        };
        Some(GaitRun { work, summary })
    }

    fn invariants(&mut self) -> Option<Invariants> {
        Some(Invariants {
            energy: self.f64()?,
            h: self.f64()?,
            px: self.opt_f64()?,
            py: self.opt_f64()?,
        })
    }

    fn observation(&mut self) -> Option<Observation> {
        Some(Observation {
            q: self.f64s()?,
            qdot: self.f64s()?,
            p: self.f64s()?,
            total: self.invariants()?,
            body: self.invariants()?,
            centre_of_mass: self.pair()?,
            ring_centre: self.pair()?,
            rings: self.list(Self::ring)?,
        })
    }

    fn ring(&mut self) -> Option<RingObservation> {
        Some(RingObservation {
            q: self.f64s()?,
            qdot: self.f64s()?,
            p: self.f64s()?,
            energy: self.f64()?,
            body: self.invariants()?,
            centre_of_mass: self.pair()?,
            ring_centre: self.pair()?,
        })
    }

    /// A count, then that many items (each at least 8 bytes: a corrupt count cannot allocate
    /// more than the entry holds).
    fn list<T>(&mut self, item: fn(&mut Self) -> Option<T>) -> Option<Vec<T>> {
        let n = self.usize()?;
        (n <= self.0.len() / 8).then_some(())?;
        (0..n).map(|_| item(self)).collect()
    }

    fn sample(&mut self) -> Option<Sample> {
        let t = self.f64()?;
        Some(Sample {
            t,
            obs: self.observation()?,
        })
    }

    fn output(&mut self) -> Option<RunOutput> {
        let samples = self.list(Self::sample)?;
        let initial = self.observation()?;
        let last = self.observation()?;
        let final_state = self.f64s()?;
        let [energy, h, energy_rel] = self.f64s()?.try_into().ok()?;
        let drift = Drift {
            energy,
            h,
            px: self.opt_f64()?,
            py: self.opt_f64()?,
            energy_rel,
        };
        let stats = Stats {
            steps: self.usize()?,
            rejected: self.usize()?,
            rhs_evals: self.usize()?,
            newton_iterations: self.usize()?,
            wall_seconds: self.f64()?,
            dt_min: self.opt_f64()?,
            dt_max: self.opt_f64()?,
        };
        Some(RunOutput {
            samples,
            initial,
            last,
            final_state,
            drift,
            stats,
        })
    }
}
