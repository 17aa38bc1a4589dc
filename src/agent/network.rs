//! The learner's networks behind one trait: what the policy gradient and
//! the baseline need of a network, whatever it remembers.
//!
//! - [`Memoryless`]: the paper's one tanh layer, `x ++ ω` in, no state.
//! - [`Recurrent`]: an LSTM stepped at every decision, its state carried
//!   through the episode, trained by backpropagation through the episode.
//! - [`Window`]: the published code's LSTM, stateless, reading the last
//!   `width` decisions of the episode, zero-padded in front.
//!
//! A network acts at every decision of the batch in order (a fixed one only
//! moves a state), keeping what its backward pass needs of the decisions it
//! sampled; the update then hands it one output gradient per sampled
//! decision. The critic is fitted to the returns over the same batch.

use super::trace::{Trace, NO_SLOT};
use super::LearnerConfig;
use crate::nn::{Adam, LstmNet, Mlp, SparseInput, Tape, ZERO_STATE};
use crate::Rng;
use rand::seq::SliceRandom;

/// `grad(e, output, dout)`: the gradient of a loss with respect to the
/// output at decision `e`, written to `dout`.
pub(super) type OutputGrad<'a> = dyn FnMut(usize, &[f32], &mut [f32]) + 'a;

/// One of the learner's two networks, as the learner uses it.
pub(super) trait Network: std::fmt::Debug + Send + Sync {
    /// A boxed copy.
    fn clone_box(&self) -> Box<dyn Network>;
    /// Parameters, flat.
    fn params(&self) -> &[f32];
    /// Parameters, to overwrite.
    fn params_mut(&mut self) -> &mut [f32];
    /// Gradients accumulated since the last step.
    fn grads(&self) -> &[f32];
    /// Sets the gradients to zero.
    fn zero_grad(&mut self);
    /// One Adam step over the gradients (which it zeroes).
    fn adam_step(&mut self, adam: &mut Adam);
    /// The weights changed (an Adam step, or overwritten): forget what was
    /// computed with the old ones.
    fn weights_changed(&mut self) {}
    /// (inputs, hidden units, outputs).
    fn shape(&self) -> (usize, usize, usize);
    /// Sets the weights and biases of the outputs in `outputs` to zero
    /// (those outputs are then 0 whatever the input, until trained).
    fn zero_outputs(&mut self, outputs: std::ops::Range<usize>);

    /// An episode starts: a state goes back to zero.
    fn start_episode(&mut self) {}
    /// Decision `e` of the batch was recorded in `trace` (its input is
    /// `trace.input(e)`). With `out`, writes the network's output there and
    /// keeps what [`Network::backward`] needs for it; without (a fixed
    /// decision), only moves the state.
    fn act(&mut self, trace: &Trace, e: usize, out: Option<&mut [f32]>);
    /// Accumulates the gradient of the loss whose gradient with respect to
    /// the output of sampled decision `e` (the `slot`-th) is `dout`; called
    /// for each, in order, then [`Network::finish_backward`].
    fn backward(&mut self, trace: &Trace, e: usize, slot: usize, dout: &[f32]);
    /// Completes what `backward` deferred (backpropagation through time).
    fn finish_backward(&mut self) {}
    /// The batch is learned: forget what acting kept.
    fn end_batch(&mut self);

    /// The output (a value network's one) at every sampled decision of the
    /// batch, in order, with the current weights.
    fn values(&mut self, trace: &Trace, values: &mut Vec<f32>);
    /// Fits the output to `trace.ret` by mean squared error, with Adam:
    /// `critic_epochs` passes over shuffled minibatches of `critic_batch`
    /// decisions, one Adam step after each (Keras' `fit`).
    fn fit(&mut self, trace: &Trace, config: &LearnerConfig, adam: &mut Adam, rng: &mut Rng) {
        let mut order: Vec<u32> = (0..trace.len() as u32).collect();
        for _ in 0..config.critic_epochs {
            order.shuffle(rng);
            for batch in order.chunks(config.critic_batch) {
                let scale = 2.0 / batch.len() as f32;
                self.train_entries(trace, batch, &mut |e, v, dv| dv[0] = scale * (v[0] - trace.ret[e]));
                self.adam_step(adam);
            }
        }
    }

    /// The output at every decision of the batch, in order, with the current
    /// weights: `f(e, output)` (PPO's old values).
    fn evaluate(&mut self, trace: &Trace, f: &mut dyn FnMut(usize, &[f32]));
    /// One minibatch of a loss over the outputs at `entries` (sorted; for an
    /// LSTM, whole episodes): at each, `grad(e, output, dout)` writes the
    /// loss's gradient with respect to the output, which is accumulated into
    /// the gradients (no step is taken).
    fn train_entries(&mut self, trace: &Trace, entries: &[u32], grad: &mut OutputGrad);
    /// Multiplies the accumulated gradients by `s` (gradient-norm clipping).
    fn scale_grads(&mut self, s: f32);

    /// Starts a sequence of [`Network::inspect`] calls.
    fn reset_inspection(&mut self) {}
    /// The output at the next decision of the inspected sequence, on
    /// `input`, apart from training.
    fn inspect(&mut self, input: &SparseInput, out: &mut [f32]);
}

/// The methods every network implements alike over its `net` (an `Mlp` or
/// an `LstmNet`, both with flat `params` and `grads`).
macro_rules! shared {
    () => {
        fn clone_box(&self) -> Box<dyn Network> {
            Box::new(self.clone())
        }
        fn params(&self) -> &[f32] {
            &self.net.params
        }
        fn grads(&self) -> &[f32] {
            &self.net.grads
        }
        fn zero_grad(&mut self) {
            self.net.zero_grad();
        }
        fn params_mut(&mut self) -> &mut [f32] {
            self.weights_changed();
            &mut self.net.params
        }
        fn adam_step(&mut self, adam: &mut Adam) {
            adam.step(&mut self.net.params, &mut self.net.grads);
            self.weights_changed();
        }
        fn scale_grads(&mut self, s: f32) {
            for g in &mut self.net.grads {
                *g *= s;
            }
        }
        fn zero_outputs(&mut self, outputs: std::ops::Range<usize>) {
            let layer = self.output_layer();
            zero_columns(&mut self.net.params, layer, outputs);
            self.weights_changed();
        }
    };
}

/// Zeroes the weights and biases of `outputs` in `layer` (its weights are
/// stored input by input, `n_out` per input, then the biases).
fn zero_columns(params: &mut [f32], layer: crate::nn::Dense, outputs: std::ops::Range<usize>) {
    for i in 0..=layer.n_in {
        let row = layer.offset + i * layer.n_out;
        params[row + outputs.start..row + outputs.end].fill(0.0);
    }
}

impl Clone for Box<dyn Network> {
    fn clone(&self) -> Self {
        self.clone_box()
    }
}

/// The paper's network: one dense tanh layer.
#[derive(Clone, Debug)]
pub(super) struct Memoryless {
    net: Mlp,
    /// Hidden activations of sampled decisions, kept from acting: the
    /// weights do not change until the update.
    kept: Vec<f32>,
    h: Vec<f32>,
    dh: Vec<f32>,
    out: Vec<f32>,
    dout: Vec<f32>,
}

impl Memoryless {
    pub(super) fn new(net: Mlp) -> Memoryless {
        let (n, m) = (net.n_hidden(), net.n_out());
        Memoryless { net, kept: vec![], h: vec![0.0; n], dh: vec![0.0; n], out: vec![0.0; m], dout: vec![0.0; m] }
    }
}

impl Memoryless {
    fn output_layer(&self) -> crate::nn::Dense {
        self.net.output
    }
}

impl Network for Memoryless {
    shared!();
    fn shape(&self) -> (usize, usize, usize) {
        (self.net.n_in(), self.net.n_hidden(), self.net.n_out())
    }
    fn act(&mut self, trace: &Trace, e: usize, out: Option<&mut [f32]>) {
        if let Some(out) = out {
            self.net.forward(trace.input(e), &mut self.h, out);
            self.kept.extend_from_slice(&self.h);
        }
    }
    fn backward(&mut self, trace: &Trace, e: usize, slot: usize, dout: &[f32]) {
        let nh = self.h.len();
        self.net.backward(trace.input(e), &self.kept[slot * nh..(slot + 1) * nh], dout, &mut self.dh);
    }
    fn end_batch(&mut self) {
        self.kept.clear();
    }
    fn values(&mut self, trace: &Trace, values: &mut Vec<f32>) {
        let mut v = [0.0];
        for e in 0..trace.len() {
            if trace.slot[e] != NO_SLOT {
                self.net.forward(trace.input(e), &mut self.h, &mut v);
                values.push(v[0]);
            }
        }
    }
    fn evaluate(&mut self, trace: &Trace, f: &mut dyn FnMut(usize, &[f32])) {
        for e in 0..trace.len() {
            self.net.forward(trace.input(e), &mut self.h, &mut self.out);
            f(e, &self.out);
        }
    }
    fn train_entries(&mut self, trace: &Trace, entries: &[u32], grad: &mut OutputGrad) {
        for &e in entries {
            let input = trace.input(e as usize);
            self.net.forward(input, &mut self.h, &mut self.out);
            grad(e as usize, &self.out, &mut self.dout);
            self.net.backward(input, &self.h, &self.dout, &mut self.dh);
        }
    }
    fn inspect(&mut self, input: &SparseInput, out: &mut [f32]) {
        self.net.forward(input, &mut self.h, out);
    }
}

/// An LSTM whose state runs through the episode.
#[derive(Clone, Debug)]
pub(super) struct Recurrent {
    net: LstmNet,
    /// A step per decision of the batch (fixed ones too: the state evolves
    /// through them), in trace order.
    tape: Tape,
    /// The step holding the state now.
    state: u32,
    /// One episode at a time, for the values and the fit.
    scratch: Tape,
    /// The batch's episodes, shuffled by the fit.
    episodes: Vec<std::ops::Range<usize>>,
    inspected: Tape,
    out: Vec<f32>,
    dout: Vec<f32>,
}

impl Recurrent {
    pub(super) fn new(net: LstmNet) -> Recurrent {
        let out = vec![0.0; net.head.n_out];
        Recurrent {
            tape: net.tape(),
            scratch: net.tape(),
            episodes: vec![],
            inspected: net.tape(),
            state: ZERO_STATE,
            dout: out.clone(),
            net,
            out,
        }
    }

    /// Steps `tape` from the zero state over `range` of the batch.
    fn run(net: &LstmNet, tape: &mut Tape, trace: &Trace, range: std::ops::Range<usize>) {
        tape.clear();
        let mut t = ZERO_STATE;
        for e in range {
            t = net.push(tape, trace.input(e), t);
        }
    }
}

impl Recurrent {
    fn output_layer(&self) -> crate::nn::Dense {
        self.net.head
    }
}

impl Network for Recurrent {
    shared!();
    fn shape(&self) -> (usize, usize, usize) {
        (self.net.lstm.n_in, self.net.lstm.units, self.net.head.n_out)
    }
    fn start_episode(&mut self) {
        self.state = ZERO_STATE;
    }
    fn act(&mut self, trace: &Trace, e: usize, out: Option<&mut [f32]>) {
        debug_assert_eq!(self.tape.len(), e, "a recurrent network acts at every decision");
        self.state = self.net.push(&mut self.tape, trace.input(e), self.state);
        if let Some(out) = out {
            self.net.output(self.tape.h(self.state), out);
        }
    }
    fn backward(&mut self, _: &Trace, e: usize, _: usize, dout: &[f32]) {
        self.net.backward_output(&mut self.tape, e as u32, dout);
    }
    fn finish_backward(&mut self) {
        self.net.backward_to(&mut self.tape, 0);
    }
    fn end_batch(&mut self) {
        self.tape.clear();
        self.state = ZERO_STATE;
    }
    fn values(&mut self, trace: &Trace, values: &mut Vec<f32>) {
        for range in trace.episodes() {
            let start = range.start;
            Self::run(&self.net, &mut self.scratch, trace, range.clone());
            for e in range {
                if trace.slot[e] != NO_SLOT {
                    self.net.output(self.scratch.h((e - start) as u32), &mut self.out);
                    values.push(self.out[0]);
                }
            }
        }
    }
    /// Whole episodes, shuffled, one Adam step each, through each by BPTT.
    fn fit(&mut self, trace: &Trace, config: &LearnerConfig, adam: &mut Adam, rng: &mut Rng) {
        let mut episodes = std::mem::take(&mut self.episodes);
        episodes.clear();
        episodes.extend(trace.episodes());
        let mut entries = vec![];
        for _ in 0..config.critic_epochs {
            episodes.shuffle(rng);
            for range in &episodes {
                entries.clear();
                entries.extend(range.start as u32..range.end as u32);
                let scale = 2.0 / range.len() as f32;
                self.train_entries(trace, &entries, &mut |e, v, dv| dv[0] = scale * (v[0] - trace.ret[e]));
                self.adam_step(adam);
            }
        }
        self.episodes = episodes;
    }
    fn evaluate(&mut self, trace: &Trace, f: &mut dyn FnMut(usize, &[f32])) {
        for range in trace.episodes() {
            let start = range.start;
            Self::run(&self.net, &mut self.scratch, trace, range.clone());
            for e in range {
                self.net.output(self.scratch.h((e - start) as u32), &mut self.out);
                f(e, &self.out);
            }
        }
    }
    /// Each episode among `entries` from the zero state, by BPTT through it.
    fn train_entries(&mut self, trace: &Trace, entries: &[u32], grad: &mut OutputGrad) {
        let mut dout = std::mem::take(&mut self.dout);
        let mut rest = entries;
        while let Some(&first) = rest.first() {
            let range = trace.episode_range(first as usize);
            debug_assert_eq!(range.start, first as usize, "an LSTM trains on whole episodes");
            let len = range.len().min(rest.len());
            Self::run(&self.net, &mut self.scratch, trace, range.start..range.start + len);
            for t in 0..len {
                self.net.output(self.scratch.h(t as u32), &mut self.out);
                grad(range.start + t, &self.out, &mut dout);
                self.net.backward_output(&mut self.scratch, t as u32, &dout);
            }
            self.net.backward_to(&mut self.scratch, 0);
            rest = &rest[len..];
        }
        self.dout = dout;
    }
    fn reset_inspection(&mut self) {
        self.inspected.clear();
    }
    fn inspect(&mut self, input: &SparseInput, out: &mut [f32]) {
        let prev = match self.inspected.len() {
            0 => ZERO_STATE,
            n => n as u32 - 1,
        };
        let t = self.net.push(&mut self.inspected, input, prev);
        self.net.output(self.inspected.h(t), out);
    }
}

/// The published LSTM feeding: at every decision a stateless LSTM reads the
/// last `width` decisions of the episode, zero-padded in front.
///
/// The padded steps start from the zero state on empty inputs, so their
/// states are the same in every window: they are computed once per weights,
/// as a chain at the start of the tape that each window continues from
/// (a window with `p` pads starts from the chain's step `p − 1`). The
/// windows of the actor's sampled decisions stay on the tape from acting,
/// so the update's one backward pass runs through them all and then the
/// chain, which gathers its gradient from every window.
#[derive(Clone, Debug)]
pub(super) struct Window {
    net: LstmNet,
    width: usize,
    tape: Tape,
    /// Steps of the padding chain on `tape`, valid for the current weights.
    padding: usize,
    /// The last step of each sampled decision's window, kept on `tape` from
    /// acting (the actor's weights do not change until the update).
    kept: Vec<u32>,
    out: Vec<f32>,
    dout: Vec<f32>,
    /// The inputs of the inspected sequence.
    inspected: Vec<Vec<(u32, f32)>>,
    /// The inspected window's steps, reused from call to call.
    inspect_tape: Tape,
}

impl Window {
    pub(super) fn new(net: LstmNet, width: usize) -> Window {
        let out = vec![0.0; net.head.n_out];
        Window {
            tape: net.tape(),
            inspect_tape: net.tape(),
            net,
            width,
            padding: 0,
            kept: vec![],
            dout: out.clone(),
            out,
            inspected: vec![],
        }
    }

    /// The entries of the window ending at decision `e`, and its padding.
    fn window(&self, trace: &Trace, e: usize) -> (std::ops::Range<usize>, usize) {
        let start = trace.episode_of(e);
        let first = start.max((e + 1).saturating_sub(self.width));
        (first..e + 1, self.width - (e + 1 - first))
    }

    /// A tape starting with the padding chain of `pads` steps (built anew,
    /// on an empty tape, if it has another length).
    fn pad(&mut self, pads: usize) {
        if self.padding != pads {
            self.forget_padding();
            let mut t = ZERO_STATE;
            for _ in 0..pads {
                t = self.net.push(&mut self.tape, &[], t);
            }
            self.padding = pads;
        }
    }

    /// Pushes the window ending at `e` after the padding chain; returns its
    /// last step.
    fn push_window(&mut self, trace: &Trace, e: usize) -> u32 {
        let (range, pads) = self.window(trace, e);
        debug_assert!(pads <= self.padding);
        let mut t = if pads == 0 { ZERO_STATE } else { pads as u32 - 1 };
        for x in range {
            t = self.net.push(&mut self.tape, trace.input(x), t);
        }
        t
    }

    /// Empties the tape: the padding chain and the kept windows.
    fn forget_padding(&mut self) {
        self.tape.clear();
        self.kept.clear();
        self.padding = 0;
    }
}

impl Window {
    fn output_layer(&self) -> crate::nn::Dense {
        self.net.head
    }
}

impl Network for Window {
    shared!();
    /// The padding chain, and the windows acted with, are stale.
    fn weights_changed(&mut self) {
        self.forget_padding();
    }
    fn shape(&self) -> (usize, usize, usize) {
        (self.net.lstm.n_in, self.net.lstm.units, self.net.head.n_out)
    }
    /// Each sampled decision's window stays on the tape after the padding
    /// chain, for the backward pass through them all.
    fn act(&mut self, trace: &Trace, e: usize, out: Option<&mut [f32]>) {
        if let Some(out) = out {
            self.pad(self.width - 1);
            let t = self.push_window(trace, e);
            self.kept.push(t);
            self.net.output(self.tape.h(t), out);
        }
    }
    fn backward(&mut self, _: &Trace, _: usize, slot: usize, dout: &[f32]) {
        self.net.backward_output(&mut self.tape, self.kept[slot], dout);
    }
    fn finish_backward(&mut self) {
        self.net.backward_to(&mut self.tape, 0);
        // The chain's gathered gradients are spent.
        self.forget_padding();
    }
    fn end_batch(&mut self) {
        self.forget_padding();
    }
    fn values(&mut self, trace: &Trace, values: &mut Vec<f32>) {
        self.pad(self.width - 1);
        for e in 0..trace.len() {
            if trace.slot[e] != NO_SLOT {
                self.tape.truncate(self.padding);
                let t = self.push_window(trace, e);
                self.net.output(self.tape.h(t), &mut self.out);
                values.push(self.out[0]);
            }
        }
    }
    fn evaluate(&mut self, trace: &Trace, f: &mut dyn FnMut(usize, &[f32])) {
        self.pad(self.width - 1);
        for e in 0..trace.len() {
            self.tape.truncate(self.padding);
            let t = self.push_window(trace, e);
            self.net.output(self.tape.h(t), &mut self.out);
            f(e, &self.out);
        }
    }
    /// Windows as independent samples, as Keras' `fit`; the minibatch
    /// builds the padding chain its windows need.
    fn train_entries(&mut self, trace: &Trace, entries: &[u32], grad: &mut OutputGrad) {
        let mut dout = std::mem::take(&mut self.dout);
        let pads = entries.iter().map(|&e| self.window(trace, e as usize).1).max().unwrap_or(0);
        self.forget_padding();
        self.pad(pads);
        for &e in entries {
            let t = self.push_window(trace, e as usize);
            self.net.output(self.tape.h(t), &mut self.out);
            grad(e as usize, &self.out, &mut dout);
            self.net.backward_output(&mut self.tape, t, &dout);
        }
        self.net.backward_to(&mut self.tape, 0);
        self.forget_padding();
        self.dout = dout;
    }
    fn reset_inspection(&mut self) {
        self.inspected.clear();
    }
    fn inspect(&mut self, input: &SparseInput, out: &mut [f32]) {
        self.inspected.push(input.to_vec());
        let n = self.inspected.len().min(self.width);
        let tape = &mut self.inspect_tape;
        tape.clear();
        let mut t = ZERO_STATE;
        for _ in n..self.width {
            t = self.net.push(tape, &[], t);
        }
        for x in &self.inspected[self.inspected.len() - n..] {
            t = self.net.push(tape, x, t);
        }
        self.net.output(tape.h(t), out);
    }
}
