//! The stage cache: stage results keyed by the values of the axes each stage depends on, the
//! last stage's window projections, and the track nodes a sweep's windows can reach.

use super::*;

/// A stage index and the bit patterns of the values of the axes it depends on.
pub(super) type StageKey = (usize, Vec<u64>);
/// A cached projection, filled once.
pub(super) type Slot = Arc<Mutex<Option<Arc<FrfArray>>>>;
/// A stage's result, whether it is symmetric, and the conditioning of the stages that made it.
#[derive(Debug, Clone)]
pub(super) struct StageResult {
    pub(super) frf: Arc<FrfArray>,
    pub(super) symmetry: Symmetry,
    pub(super) conditions: Vec<StageCondition>,
}
/// A cached stage result, filled once.
pub(super) type StageSlot = Arc<Mutex<Option<StageResult>>>;

/// A stage index, the input stage it projects with that stage's key, and per contact the track
/// labels its window holds.
pub(super) type ProjectionKey = (usize, usize, Vec<u64>, Vec<(ContactId, Vec<u64>)>);

/// The track nodes a window holds (label, machine-frame coordinates) and the window centre.
pub(super) type Window = (Vec<(u64, [f64; 3])>, [f64; 3]);

/// Tolerance of the modal substructures' compressed modal factors
/// ([`ModalFactors::compressed`]): each factor h_r(ω) is reproduced to 1e-14 of its own
/// largest value on the grid, so the per-pose synthesis costs the factors' rank (tens of terms
/// per segment of lines) instead of every mode. The bound is relative to each factor's peak, not
/// to its value on a line, and an ill-conditioned interface amplifies it: at 1e-12, random
/// property cases reached 4.5e-8 on a line with κ(Z) ≈ 4 × 10³ (docs/verification.md,
/// property 8), so the stages keep two more digits than that.
pub const FACTOR_COMPRESSION: f64 = 1e-14;

/// Bytes of projected track windows the cache keeps; beyond it projections are computed and not
/// stored, so a sweep whose windows keep meeting new node sets cannot grow memory without bound.
pub(super) const PROJECTION_CACHE_BYTES: usize = 512 << 20;

/// How well conditioned one stage's interface system was at a pose: its worst frequency line.
///
/// The reciprocal condition estimate is the coupling's (see [`rcsa_core::CoupledFrf::rcond`]):
/// near 1 for a well-posed interface, and about 10⁻ᵏ where the coupled receptance has lost about
/// k significant digits to the interface solve. Stages at or below
/// [`CouplingOptions::singular_rcond`] are refused as singular and never reported here.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StageCondition {
    /// Index into the plan's stages.
    pub stage: usize,
    /// The smallest reciprocal condition estimate over the stage's frequency lines, by the
    /// cache's [`CouplingOptions::condition_estimate`].
    pub rcond: f64,
    /// The first line with that estimate (Hz).
    pub hz: f64,
}

/// Adds `from`'s entries to `into`, one per stage, in stage order. Two inputs of a stage may
/// share an earlier stage; at one pose it is the same evaluation, so its entry is kept once.
pub(super) fn merge_conditions(into: &mut Vec<StageCondition>, from: &[StageCondition]) {
    for c in from {
        if !into.iter().any(|d| d.stage == c.stage) {
            into.push(*c);
        }
    }
    into.sort_by_key(|c| c.stage);
}

/// Stage results kept across poses, shared between threads of a sweep. The last stage (which
/// depends on every axis that changes anything) is never stored, so memory grows with the number
/// of distinct values of the earlier stages' axes, not with the number of poses.
#[derive(Debug, Default)]
pub struct StageCache {
    /// One slot per key; a slot's own lock makes other threads wait for a result being computed
    /// instead of computing it again. Stages only wait on lower-numbered stages, so locks are
    /// always taken in decreasing stage order and cannot deadlock.
    pub(super) map: Mutex<HashMap<StageKey, StageSlot>>,
    pub(super) hits: AtomicUsize,
    pub(super) misses: AtomicUsize,
    /// Projections of kept track nodes onto windows, same locking scheme as `map`.
    pub(super) projections: Mutex<HashMap<ProjectionKey, Slot>>,
    pub(super) projection_bytes: AtomicUsize,
    pub(super) projection_hits: AtomicUsize,
    /// Per contact, the track nodes some pose of the sweep puts in its window; earlier stages
    /// keep only these as nodal DOFs. `None`: every candidate (poses not known in advance).
    pub(super) reachable: Option<Vec<Option<BTreeSet<u64>>>>,
    /// How every stage is coupled. Part of the cache, so that its results all come from one
    /// setting.
    pub(super) options: CouplingOptions,
    /// Per modal substructure, its modal factors on the grid last used (they depend on its
    /// modes alone, not on the points its shapes are projected to).
    pub(super) factors: Mutex<HashMap<SubId, Arc<ModalFactors>>>,
}

impl StageCache {
    /// The same cache, emptied, with stages coupled under `options` (the default is
    /// [`CouplingOptions::default`]): the condition estimate the stages report and the
    /// reciprocal condition at which an interface counts as singular. Stored results are
    /// dropped, so that every result the cache serves comes from one setting.
    pub fn with_options(self, options: CouplingOptions) -> Self {
        Self {
            options,
            reachable: self.reachable,
            ..Self::default()
        }
    }

    /// How stages are coupled.
    pub fn options(&self) -> &CouplingOptions {
        &self.options
    }

    /// A cache for a sweep of `model` over `poses`: stages carry only the track nodes these
    /// poses' windows reach, which shrinks the stored results and every stage that handles
    /// them. Results are then valid for these poses only (or any pose whose windows stay on
    /// those nodes); for arbitrary poses use `StageCache::default()`.
    pub fn for_model(model: &Model, poses: &[Pose]) -> Result<Self> {
        let (m, plan, subs) = (model.machine(), model.plan(), model.substructures());
        let layout = Layout::new(m, plan);
        let candidates: Vec<Vec<(u64, [f64; 3])>> = m.contact_ids().map(|k| track_candidates(m, subs, k)).collect();
        let mut reachable: Vec<Option<BTreeSet<u64>>> = layout
            .nodal_track
            .iter()
            .map(|&nodal| nodal.then(BTreeSet::new))
            .collect();
        for pose in poses {
            let frames = body_frames(m, pose)?;
            for (k, reach) in m.contact_ids().zip(reachable.iter_mut()) {
                let Some(reach) = reach else { continue };
                let (c, window) = (m.contact(k), &m.contact_spec(k).window);
                let (fc, ft) = (frames[c.carriage.index()], frames[c.track.index()]);
                reach.extend(
                    candidates[k.index()]
                        .iter()
                        .filter(|n| in_region(window, fc.inverse_apply(ft.apply(n.1))))
                        .map(|n| n.0),
                );
            }
        }
        Ok(Self {
            reachable: Some(reachable),
            ..Self::default()
        })
    }

    /// Stage evaluations answered from the cache.
    pub fn hits(&self) -> usize {
        self.hits.load(Ordering::Relaxed)
    }

    /// Stage evaluations computed.
    pub fn misses(&self) -> usize {
        self.misses.load(Ordering::Relaxed)
    }

    /// Number of stored stage results.
    pub fn len(&self) -> usize {
        self.map.lock().map_or(0, |m| {
            m.values().filter(|v| v.lock().is_ok_and(|x| x.is_some())).count()
        })
    }

    /// Whether nothing is stored.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Window projections answered from the cache.
    pub fn projection_hits(&self) -> usize {
        self.projection_hits.load(Ordering::Relaxed)
    }

    /// Substructure s's modal factors on `grid`, for `model` (its modes at any points):
    /// computed on first use, compressed to [`FACTOR_COMPRESSION`], and kept.
    pub(super) fn modal_factors(
        &self,
        s: SubId,
        model: &ModalModel,
        grid: &FrequencyGrid,
    ) -> Result<Arc<ModalFactors>> {
        let mut map = self.factors.lock().unwrap_or_else(|e| e.into_inner());
        if let Some(hit) = map.get(&s).filter(|f| f.fits(model, grid)) {
            return Ok(hit.clone());
        }
        let factors = Arc::new(ModalFactors::compressed(model, grid, FACTOR_COMPRESSION)?);
        map.insert(s, factors.clone());
        Ok(factors)
    }

    /// The projection under `key`, computed by `compute` on a miss and stored while the byte
    /// budget lasts.
    pub(super) fn projection(
        &self,
        key: ProjectionKey,
        compute: impl FnOnce() -> Result<FrfArray>,
    ) -> Result<Arc<FrfArray>> {
        let slot = {
            let mut map = self.projections.lock().unwrap_or_else(|e| e.into_inner());
            map.entry(key.clone()).or_default().clone()
        };
        let mut guard = slot.lock().unwrap_or_else(|e| e.into_inner());
        if let Some(hit) = guard.as_ref() {
            self.projection_hits.fetch_add(1, Ordering::Relaxed);
            return Ok(hit.clone());
        }
        let result = Arc::new(compute()?);
        let bytes = std::mem::size_of_val(result.data());
        if self.projection_bytes.fetch_add(bytes, Ordering::Relaxed) + bytes <= PROJECTION_CACHE_BYTES {
            *guard = Some(result.clone());
        } else {
            self.projection_bytes.fetch_sub(bytes, Ordering::Relaxed);
            // Threads take the map lock before a slot lock and never the other way round while
            // waiting, so removing the empty slot here cannot deadlock.
            self.projections.lock().unwrap_or_else(|e| e.into_inner()).remove(&key);
        }
        Ok(result)
    }
}
