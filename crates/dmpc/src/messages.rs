//! What a robot transmits to its neighbours (paper Algorithm 1, lines 7–8; eqs (24)–(25)).
//!
//! A message is the *only* way a robot learns of another. It is built by the sender at the end
//! of its step `k − 1`, from that step's optimal plan, and is read by receivers at step `k`:
//! - `controls[s] = û(k + s | k)`, `s = 0..N_p` — the assumed control sequence (24): the previous
//!   optimum shifted by one step, with its last input repeated;
//! - `states[s] = x̂(k + s | k)`, `s = 0..=N_p` — the assumed state trajectory (25) that those
//!   controls produce from the sender's predicted state for step `k`.
//!
//! So a receiver never sees the sender's *current* state: only what the sender predicted one step
//! earlier. With the reference relay on
//! ([`DmpcSettings::reference_relay_gain`](crate::DmpcSettings::reference_relay_gain) above 0)
//! a message also carries the sender's estimate of the reference over the horizon.
//! At `k = 0` (Algorithm 1, line 2) every robot announces its initial state with zero
//! controls. Messages are plain serde data so that they can cross process and machine boundaries
//! unchanged.

use mwmr_model::wrap_angle;
use serde::{Deserialize, Serialize};

/// Identifier of a robot (unique within a scenario).
pub type RobotId = u32;

/// One robot's broadcast for step `step`.
#[derive(Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct AgentMessage {
    /// The sender's id.
    pub sender: RobotId,
    /// The step `k` at which the assumed trajectories start (built at step `k − 1`).
    pub step: u64,
    /// The sender's formation offset `h_j` (m) in force when it sent the message.
    pub offset: [f64; 2],
    /// Assumed controls `û_j(k + s | k)`, `s = 0..N_p` (N·m per wheel).
    pub controls: Vec<[f64; 4]>,
    /// Assumed states `x̂_j(k + s | k)`, `s = 0..=N_p`: `(x, y, θ, q̇1..q̇4)`.
    pub states: Vec<[f64; 7]>,
    /// The sender's estimate of the reference pose `x_r(k + s)`, `s = 0..=N_p`: `(x, y, θ)`.
    /// The leader samples the reference it knows; a follower forwards the estimate of the
    /// neighbour fewest hops from the leader. Empty when relaying is off or none was heard.
    #[serde(default)]
    pub reference: Vec<[f64; 3]>,
    /// Hops from the leader of `reference` (0: the leader's own samples).
    #[serde(default)]
    pub hops: u32,
    /// Set by a receiver on a copy it keeps for its collision terms only: a late plan as sent,
    /// beside the copy bent to its sender's sensed velocity. Never sent.
    #[serde(skip)]
    pub collision_only: bool,
}

impl Clone for AgentMessage {
    fn clone(&self) -> Self {
        Self {
            sender: self.sender,
            step: self.step,
            offset: self.offset,
            controls: self.controls.clone(),
            states: self.states.clone(),
            reference: self.reference.clone(),
            hops: self.hops,
            collision_only: self.collision_only,
        }
    }

    /// Reuses this message's buffers: filling an inbox every step then allocates nothing.
    fn clone_from(&mut self, source: &Self) {
        self.sender = source.sender;
        self.step = source.step;
        self.offset = source.offset;
        self.controls.clone_from(&source.controls);
        self.states.clone_from(&source.states);
        self.reference.clone_from(&source.reference);
        self.hops = source.hops;
        self.collision_only = source.collision_only;
    }
}

/// Makes `list[i]` a copy of `m` (reusing its buffers), or pushes one when `i` is the length.
pub fn refill_one(list: &mut Vec<AgentMessage>, i: usize, m: &AgentMessage) {
    match list.get_mut(i) {
        Some(slot) => slot.clone_from(m),
        None => list.push(m.clone()),
    }
}

/// Makes `inbox` a copy of `messages`, in order, reusing the buffers of the messages it held.
pub fn refill_inbox<'a>(
    inbox: &mut Vec<AgentMessage>,
    messages: impl IntoIterator<Item = &'a AgentMessage>,
) {
    let mut n = 0;
    for m in messages {
        refill_one(inbox, n, m);
        n += 1;
    }
    inbox.truncate(n);
}

impl AgentMessage {
    /// Whether read at step `now` it is older than the one step of the paper's network.
    pub fn is_stale(&self, now: u64) -> bool {
        self.step < now
    }

    /// The assumed state `x̂(now + s)`, read like (24): an older message is shifted by its age,
    /// and past its end the pose goes on at the rate of its last two states (wheel speeds held),
    /// rather than stopping where the plan ends. `None` if the message has no states.
    pub fn state_at(&self, now: u64, s: usize) -> Option<[f64; 7]> {
        read_at(&self.states, self.index(now, s), false)
    }

    /// As [`state_at`](Self::state_at), but held at the last state past the end.
    pub fn state_held_at(&self, now: u64, s: usize) -> Option<[f64; 7]> {
        let i = self.index(now, s);
        self.states
            .get(i.min(self.states.len().checked_sub(1)?))
            .copied()
    }

    /// The assumed states `x̂(now + 1) ..= x̂(now + n)` when the plan covers them all (then
    /// each is what [`state_at`](Self::state_at) and [`state_held_at`](Self::state_held_at) give).
    pub fn states_after(&self, now: u64, n: usize) -> Option<&[[f64; 7]]> {
        let first = self.index(now, 1);
        self.states.get(first..first.checked_add(n)?)
    }

    /// Shifts the assumed positions so that the one for step `now` is `position` (where the
    /// sender is sensed): a late plan keeps its shape and is placed where its sender really is.
    pub fn reanchor(&mut self, now: u64, position: [f64; 2]) {
        let Some(last) = self.states.len().checked_sub(1) else {
            return;
        };
        let i = (now.saturating_sub(self.step) as usize).min(last);
        let (dx, dy) = (
            position[0] - self.states[i][0],
            position[1] - self.states[i][1],
        );
        for x in &mut self.states {
            x[0] += dx;
            x[1] += dy;
        }
    }

    /// Bends the assumed positions after step `now` by `(v − v̂) · (t − t_now)`, `v` the sender's
    /// sensed velocity and `v̂` the plan's at `now` (from its states `dt` apart): a late plan then
    /// leaves its sensed position at the speed its sender really has.
    pub fn rebend(&mut self, now: u64, velocity: [f64; 2], dt: f64) {
        let last = self.states.len().saturating_sub(1);
        if last == 0 {
            return;
        }
        let i = (now.saturating_sub(self.step) as usize).min(last);
        let (a, b) = if i < last { (i, i + 1) } else { (i - 1, i) };
        let planned = [
            (self.states[b][0] - self.states[a][0]) / dt,
            (self.states[b][1] - self.states[a][1]) / dt,
        ];
        let dv = [velocity[0] - planned[0], velocity[1] - planned[1]];
        for (k, x) in self.states.iter_mut().enumerate().skip(i + 1) {
            let t = (k - i) as f64 * dt;
            x[0] += dv[0] * t;
            x[1] += dv[1] * t;
        }
    }

    /// The relayed reference estimate at absolute step `now + s`, read like the assumed
    /// trajectories (an older message is shifted by its age); past its end the last two samples
    /// are extrapolated at a constant rate. `None` if the message carries no estimate.
    pub fn reference_at(&self, now: u64, s: usize) -> Option<[f64; 3]> {
        read_at(&self.reference, self.index(now, s), true)
    }

    /// The relayed reference estimate at absolute step `step`, read as
    /// [`reference_at`](Self::reference_at); `None` before the message's step or without one.
    pub fn reference_at_step(&self, step: u64) -> Option<[f64; 3]> {
        read_at(&self.reference, step.checked_sub(self.step)? as usize, true)
    }

    /// The index of absolute step `now + s` in this message's series.
    fn index(&self, now: u64, s: usize) -> usize {
        (now.saturating_sub(self.step) as usize).saturating_add(s)
    }

    /// The sender's assumed position `p̂_j(k + s | k)` (m), if `s` is within the horizon.
    pub fn position(&self, s: usize) -> Option<[f64; 2]> {
        self.states.get(s).map(|x| [x[0], x[1]])
    }

    /// The sender's assumed pose `(x, y, θ)` at `k + s`, if `s` is within the horizon.
    pub fn pose(&self, s: usize) -> Option<[f64; 3]> {
        self.states.get(s).map(|x| [x[0], x[1], x[2]])
    }
}

/// The `hops` of a reference estimate a receiver made from sensing, not from the leader's
/// samples: any relayed estimate is preferred to it, and it is never forwarded.
pub const SENSED_HOPS: u32 = u32::MAX;

/// The message of `inbox` whose reference estimate is fewest hops from the leader (the first
/// such in inbox order), if any carries one.
pub fn best_reference<'a>(inbox: &[&'a AgentMessage]) -> Option<&'a AgentMessage> {
    inbox
        .iter()
        .copied()
        .filter(|m| !m.reference.is_empty() && !m.collision_only)
        .min_by_key(|m| m.hops)
}

/// `rows[i]`, or past the end the pose `(x, y, θ)` (the first three components) carried on at
/// the rate of the last two rows, the rest held; θ's rate wrapped when `wrap_heading`.
fn read_at<const N: usize>(rows: &[[f64; N]], i: usize, wrap_heading: bool) -> Option<[f64; N]> {
    let n = rows.len();
    let last = *rows.last()?;
    if i < n {
        return Some(rows[i]);
    }
    if n == 1 {
        return Some(last);
    }
    let prev = rows[n - 2];
    let k = (i - (n - 1)) as f64;
    let mut x = last;
    for a in 0..3.min(N) {
        let d = last[a] - prev[a];
        x[a] += k * if a == 2 && wrap_heading {
            wrap_angle(d)
        } else {
            d
        };
    }
    Some(x)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn along_x(step: u64) -> AgentMessage {
        AgentMessage {
            step,
            states: (0..3)
                .map(|i| [i as f64, 0.5 * i as f64, 0.1, 1.0, 2.0, 3.0, 4.0])
                .collect(),
            ..AgentMessage::default()
        }
    }

    #[test]
    fn refilling_an_inbox_copies_every_message_whatever_it_held() {
        let mut longer = along_x(7);
        longer.sender = 4;
        longer.states.push([9.0; 7]);
        longer.reference = vec![[1.0, 2.0, 3.0]];
        longer.hops = 2;
        let source = [along_x(5), longer, AgentMessage::default()];
        let mut inbox = vec![AgentMessage::default(), along_x(1)];
        for n in [3, 1, 2, 0] {
            refill_inbox(&mut inbox, &source[..n]);
            assert_eq!(inbox, source[..n]);
        }
    }

    #[test]
    fn a_late_plan_goes_on_at_its_last_rate_past_its_end() {
        let m = along_x(5);
        assert_eq!(m.state_at(5, 1).map(|x| x[0]), Some(1.0));
        // Two steps late: s = 1 reads index 3, one past the end: x = 2 + 1, y = 1 + 0.5.
        let x = m.state_at(7, 1).expect("states");
        assert_eq!(&x[..3], &[3.0, 1.5, 0.1]);
        assert_eq!(&x[3..], &[1.0, 2.0, 3.0, 4.0]);
        assert_eq!(m.state_held_at(7, 1), Some(m.states[2]));
        assert_eq!(AgentMessage::default().state_at(0, 0), None);
    }

    #[test]
    fn reanchoring_moves_the_plan_to_the_sensed_position() {
        let mut m = along_x(5);
        m.reanchor(6, [10.0, 20.0]);
        assert_eq!(m.states[1][..2], [10.0, 20.0]);
        assert_eq!(m.states[2][..2], [11.0, 20.5]);
        assert!(m.is_stale(6) && !m.is_stale(5));
    }

    #[test]
    fn a_plan_bent_to_a_stopped_senders_velocity_stays_where_it_is_sensed() {
        // The plan moves (1, 0.5) m per 0.5 s step; its sender is sensed at rest at step 6.
        let mut m = along_x(5);
        m.reanchor(6, [10.0, 20.0]);
        m.rebend(6, [0.0, 0.0], 0.5);
        assert_eq!(m.states[0][..2], [9.0, 19.5]);
        assert_eq!(m.states[1][..2], [10.0, 20.0]);
        assert_eq!(m.states[2][..2], [10.0, 20.0]);
        // Sensed at the plan's own velocity, nothing moves.
        let mut same = along_x(5);
        same.rebend(6, [2.0, 1.0], 0.5);
        assert_eq!(same.states, along_x(5).states);
    }
}
