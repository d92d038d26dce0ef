//! The simulated radio between the robots: which messages arrive, and when (`[network]`).
//!
//! A message built at the end of step `k` (its `step` is `k + 1`) goes to every robot within
//! `R_det` of the sender at sample `k`. On the perfect network of the paper each arrives at once
//! and is read at `k + 1`. With faults each (message, receiver) is lost with probability
//! `loss_probability`, else arrives `delay_steps` plus a uniform `0..=delay_jitter_steps` steps
//! later, possibly out of order. A receiver keeps the freshest message of each sender and reads it
//! shifted by its age, as (24); one older than [`DmpcSettings::message_timeout_steps`] is
//! dropped, and its sender is no longer a formation neighbour.
//!
//! Every draw is seeded by `(run seed, step, sender, receiver)`, so a run is bit-identical for
//! any thread count; with faults off the radio is the paper's and results are unchanged.

use crate::messages::{AgentMessage, refill_inbox};
use crate::seed::{network_draw, splitmix64};
use crate::settings::DmpcSettings;
use serde::{Deserialize, Serialize};

/// Network faults, all off by default.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct NetworkSettings {
    /// Probability that a message to one receiver is lost, in `[0, 1]`.
    pub loss_probability: f64,
    /// Steps every message arrives late (0: read one step after it is built, the paper's).
    pub delay_steps: u32,
    /// A further uniform `0..=jitter` steps of delay per (message, receiver).
    pub delay_jitter_steps: u32,
    /// Algorithm 1's initialisation (line 2), each robot's announcement of `x(0)`, is a
    /// handshake done before the run: it reaches every robot in range at `k = 0`, neither lost
    /// nor late. `false` sends it through the faulty radio like any plan. Default true.
    pub reliable_start: bool,
}

impl Default for NetworkSettings {
    fn default() -> Self {
        Self {
            loss_probability: 0.0,
            delay_steps: 0,
            delay_jitter_steps: 0,
            reliable_start: true,
        }
    }
}

impl NetworkSettings {
    /// Whether every message arrives, one step old: the paper's network.
    pub fn is_perfect(&self) -> bool {
        self.loss_probability <= 0.0 && self.delay_steps == 0 && self.delay_jitter_steps == 0
    }
}

/// What the radio did over a run.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct MessageStats {
    /// (message, receiver) transmissions: one per receiver within `R_det` of the sender.
    pub sent: u64,
    /// Transmissions that arrived.
    pub delivered: u64,
    /// Transmissions lost.
    pub lost: u64,
    /// Largest age, in steps since it was built, of a message a robot read (1 on the perfect
    /// network).
    pub max_age_steps: u64,
    /// Agent-steps without an answer from the agent (a fleet's transport timed out).
    #[serde(default)]
    pub unanswered: u64,
}

/// One receiver's side of the radio: messages in flight to it and the freshest of each sender.
#[derive(Clone, Debug, Default)]
pub struct Receiver {
    /// `(arrival step, sender index, message)`.
    in_flight: Vec<(u64, usize, AgentMessage)>,
    /// The freshest message of each sender heard, by sender index.
    held: Vec<(usize, AgentMessage)>,
}

/// The radio of a run.
#[derive(Clone, Debug)]
pub struct Network {
    settings: NetworkSettings,
    timeout: u64,
    seed: u64,
    receivers: Vec<Receiver>,
    /// The figures so far.
    pub stats: MessageStats,
}

impl Network {
    /// The radio between `robots` robots of a run seeded with `seed`.
    pub fn new(settings: &NetworkSettings, dmpc: &DmpcSettings, robots: usize, seed: u64) -> Self {
        Self {
            settings: settings.clone(),
            timeout: u64::from(dmpc.message_timeout_steps),
            seed,
            receivers: vec![Receiver::default(); robots],
            stats: MessageStats::default(),
        }
    }

    /// Sends each robot's `outboxes[j]` (none: it sent nothing) to its neighbours `adjacency[i]`
    /// (the robots `i` that hear `j`), then fills `inboxes[i]` with what robot `i` reads at step `now` (the messages' own
    /// step for the ones just built): the freshest message of each sender, in sender order.
    pub fn exchange(
        &mut self,
        now: u64,
        outboxes: &[Option<&AgentMessage>],
        adjacency: &[Vec<usize>],
        inboxes: &mut [&mut Vec<AgentMessage>],
    ) {
        let s = &self.settings;
        for (i, heard) in adjacency.iter().enumerate() {
            for &j in heard {
                let Some(msg) = outboxes[j] else { continue };
                self.stats.sent += 1;
                // The start's handshake (Algorithm 1, line 2) is neither lost nor late.
                if msg.step == 0 && s.reliable_start {
                    self.receivers[i].in_flight.push((0, j, msg.clone()));
                    continue;
                }
                let draw = network_draw(self.seed, msg.step, j, i);
                let lost = (draw >> 11) as f64 * (1.0 / (1u64 << 53) as f64) < s.loss_probability;
                if lost {
                    self.stats.lost += 1;
                    continue;
                }
                let jitter = if s.delay_jitter_steps > 0 {
                    splitmix64(draw) % (u64::from(s.delay_jitter_steps) + 1)
                } else {
                    0
                };
                let arrival = msg.step + u64::from(s.delay_steps) + jitter;
                self.receivers[i].in_flight.push((arrival, j, msg.clone()));
            }
        }
        for (receiver, inbox) in self.receivers.iter_mut().zip(inboxes.iter_mut()) {
            let mut k = 0;
            while k < receiver.in_flight.len() {
                if receiver.in_flight[k].0 <= now {
                    let (_, j, msg) = receiver.in_flight.swap_remove(k);
                    self.stats.delivered += 1;
                    match receiver.held.iter_mut().find(|(s, _)| *s == j) {
                        Some(slot) if slot.1.step < msg.step => slot.1 = msg,
                        Some(_) => {}
                        None => receiver.held.push((j, msg)),
                    }
                } else {
                    k += 1;
                }
            }
            let timeout = self.timeout;
            receiver
                .held
                .retain(|(_, m)| now.saturating_sub(m.step) <= timeout);
            receiver.held.sort_by_key(|(j, _)| *j);
            for (_, m) in &receiver.held {
                self.stats.max_age_steps =
                    self.stats.max_age_steps.max(now.saturating_sub(m.step) + 1);
            }
            refill_inbox(inbox, receiver.held.iter().map(|(_, m)| m));
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn msg(step: u64, sender: u32) -> AgentMessage {
        AgentMessage {
            sender,
            step,
            ..Default::default()
        }
    }

    fn exchange(
        net: &mut Network,
        now: u64,
        out: &[AgentMessage],
        adj: &[Vec<usize>],
    ) -> Vec<Vec<AgentMessage>> {
        let mut inboxes = vec![Vec::new(); out.len()];
        let refs: Vec<Option<&AgentMessage>> = out.iter().map(Some).collect();
        let mut slots: Vec<&mut Vec<AgentMessage>> = inboxes.iter_mut().collect();
        net.exchange(now, &refs, adj, &mut slots);
        inboxes
    }

    #[test]
    fn a_delayed_message_arrives_late_and_the_freshest_is_kept() {
        let settings = NetworkSettings {
            delay_steps: 2,
            ..NetworkSettings::default()
        };
        let mut net = Network::new(&settings, &DmpcSettings::default(), 2, 1);
        let adj = vec![vec![1], vec![0]];
        // built at the end of steps 0, 1, 2 (their step 1, 2, 3), read at 1, 2, 3
        assert!(exchange(&mut net, 1, &[msg(1, 1), msg(1, 2)], &adj)[0].is_empty());
        assert!(exchange(&mut net, 2, &[msg(2, 1), msg(2, 2)], &adj)[0].is_empty());
        let got = exchange(&mut net, 3, &[msg(3, 1), msg(3, 2)], &adj);
        assert_eq!(got[0].len(), 1);
        assert_eq!(got[0][0].step, 1, "step 1's message, two steps late");
        assert_eq!(got[0][0].sender, 2);
        assert_eq!(net.stats.max_age_steps, 3);
        assert_eq!(net.stats.sent, 6);
        assert_eq!(net.stats.delivered, 2);
    }

    #[test]
    fn the_initial_announcements_arrive_at_once_unless_the_start_is_unreliable() {
        for reliable_start in [true, false] {
            let settings = NetworkSettings {
                loss_probability: 0.999_999,
                delay_steps: 3,
                reliable_start,
                ..NetworkSettings::default()
            };
            let mut net = Network::new(&settings, &DmpcSettings::default(), 2, 1);
            let adj = vec![vec![1], vec![0]];
            let got = exchange(&mut net, 0, &[msg(0, 1), msg(0, 2)], &adj);
            assert_eq!(got[0].len(), usize::from(reliable_start));
            assert_eq!(got[1].len(), usize::from(reliable_start));
            // The plans after it go through the faulty radio: all lost here.
            for k in 1..=5 {
                let got = exchange(&mut net, k, &[msg(k, 1), msg(k, 2)], &adj);
                assert!(got[0].iter().all(|m| m.step == 0), "step {k}");
            }
            assert_eq!(net.stats.delivered, 2 * u64::from(reliable_start));
        }
    }

    #[test]
    fn losses_follow_the_probability_and_stale_messages_time_out() {
        let settings = NetworkSettings {
            loss_probability: 0.2,
            ..NetworkSettings::default()
        };
        let dmpc = DmpcSettings {
            message_timeout_steps: 3,
            ..DmpcSettings::default()
        };
        let mut net = Network::new(&settings, &dmpc, 2, 7);
        let adj = vec![vec![1], vec![0]];
        for k in 1..=5000 {
            exchange(&mut net, k, &[msg(k, 1), msg(k, 2)], &adj);
        }
        let rate = net.stats.lost as f64 / net.stats.sent as f64;
        assert!((rate - 0.2).abs() < 0.02, "loss rate {rate}");
        assert_eq!(net.stats.sent, net.stats.delivered + net.stats.lost);
        // nothing sent any more: the held message ages out after the timeout
        let silent = vec![Vec::new(), Vec::new()];
        assert!(exchange(&mut net, 5010, &[msg(5010, 1), msg(5010, 2)], &silent)[0].is_empty());
    }
}
