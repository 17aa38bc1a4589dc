//! The trace of a batch of episodes: every decision in the order it was
//! made (a top-level choice before the steps of its option), its network
//! input, the output taken, its reward and discount, and what acting kept
//! for the update. Flat vectors, so that a batch costs no allocation per
//! decision once they have grown.

/// Decisions of the current batch of episodes, flat.
#[derive(Default, Debug, Clone)]
pub(super) struct Trace {
    /// `input_start[e]..input_start[e+1]` indexes `inputs`.
    pub(super) input_start: Vec<u32>,
    /// The network inputs `x ++ ω`, sparse, of every decision.
    pub(super) inputs: Vec<(u32, f32)>,
    /// The output taken at each decision.
    pub(super) chosen: Vec<u32>,
    /// `R_e = reward[e] + discount[e] · R_{e+1}`: a primitive step has its
    /// reward and γ, a top-level choice 0 and 1; a folded fixed step adds its
    /// reward to the entry before it and multiplies that entry's discount.
    pub(super) reward: Vec<f32>,
    pub(super) discount: Vec<f32>,
    /// Slot in `yhat` of a sampled decision, `u32::MAX` if fixed.
    pub(super) slot: Vec<u32>,
    /// Masked sigmoids of sampled decisions, kept from acting: the actor's
    /// weights do not change until the update.
    pub(super) yhat: Vec<f32>,
    /// A Gaussian's draw at each sampled decision, when the network has
    /// Gaussian heads (`gaussian.rs`; else empty): `x`, the mean μ and log σ
    /// it was drawn from, `stride` values each per slot (zeros where the
    /// decision drew nothing), in units of the draw's box.
    pub(super) gaussian: Vec<f32>,
    /// The head sampled decision `slot` drew from, `NO_SLOT` if none (with
    /// Gaussian heads; else empty).
    pub(super) gaussian_head: Vec<u32>,
    /// The return of each decision, once its episode has ended.
    pub(super) ret: Vec<f32>,
    /// Where each episode of the batch starts.
    pub(super) episode_start: Vec<usize>,
}

impl Trace {
    /// An empty trace.
    pub(super) fn new() -> Trace {
        Trace { input_start: vec![0], ..Trace::default() }
    }
    pub(super) fn len(&self) -> usize {
        self.chosen.len()
    }
    pub(super) fn input(&self, e: usize) -> &[(u32, f32)] {
        &self.inputs[self.input_start[e] as usize..self.input_start[e + 1] as usize]
    }
    pub(super) fn clear(&mut self) {
        self.input_start.truncate(1);
        self.inputs.clear();
        self.chosen.clear();
        self.reward.clear();
        self.discount.clear();
        self.slot.clear();
        self.yhat.clear();
        self.gaussian.clear();
        self.gaussian_head.clear();
        self.ret.clear();
        self.episode_start.clear();
    }
    /// Appends `other`'s decisions (one episode, from its entry 0) as the
    /// batch's next episode; `m` outputs per sampled decision.
    pub(super) fn append_episode(&mut self, other: &Trace, m: usize) {
        let (inputs, slots) = (self.inputs.len() as u32, (self.yhat.len() / m) as u32);
        self.episode_start.push(self.len());
        self.inputs.extend_from_slice(&other.inputs);
        self.input_start.extend(other.input_start[1..].iter().map(|s| s + inputs));
        self.chosen.extend_from_slice(&other.chosen);
        self.reward.extend_from_slice(&other.reward);
        self.discount.extend_from_slice(&other.discount);
        self.slot.extend(other.slot.iter().map(|&s| if s == NO_SLOT { s } else { s + slots }));
        self.yhat.extend_from_slice(&other.yhat);
        self.gaussian.extend_from_slice(&other.gaussian);
        self.gaussian_head.extend_from_slice(&other.gaussian_head);
    }
    /// The entries of each episode of the batch.
    pub(super) fn episodes(&self) -> impl Iterator<Item = std::ops::Range<usize>> + '_ {
        let ends = self.episode_start.iter().skip(1).copied().chain([self.len()]);
        self.episode_start.iter().zip(ends).map(|(&s, e)| s..e).filter(|r| !r.is_empty())
    }
    /// The entries of the episode of entry `e`.
    pub(super) fn episode_range(&self, e: usize) -> std::ops::Range<usize> {
        let i = self.episode_start.partition_point(|&s| s <= e);
        let end = self.episode_start.get(i).copied().unwrap_or(self.len());
        self.episode_of(e)..end
    }
    /// Where the episode of entry `e` starts.
    pub(super) fn episode_of(&self, e: usize) -> usize {
        let i = self.episode_start.partition_point(|&s| s <= e);
        if i == 0 {
            0
        } else {
            self.episode_start[i - 1]
        }
    }
}

/// The `slot` of a decision that was not sampled.
pub(super) const NO_SLOT: u32 = u32::MAX;
