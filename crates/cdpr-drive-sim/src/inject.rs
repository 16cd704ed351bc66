//! Fault injection: the scenario's due faults act on the plant (cut, slip), the drive (restart)
//! or the published stream (stall, drop, duplicate, reorder, corrupt values). Allocation free.

use cdpr_wire::EncoderSample;
use rand::RngExt;

use crate::scenario::{BadValue, FaultKind, SampleField};
use crate::sim::{DriveSim, Publish, nonzero};
use crate::truth::CutEvent;

#[derive(Debug, Clone, Copy)]
pub(crate) struct ActiveBad {
    pub(crate) field: SampleField,
    pub(crate) cable: usize,
    pub(crate) value: BadValue,
    pub(crate) left: u32,
}

pub(crate) const MAX_ACTIVE_BAD: usize = 8;

/// Stream faults in progress (counted down per sample).
#[derive(Debug, Clone, Copy, Default)]
pub(crate) struct Pending {
    pub(crate) stall_left: u64,
    pub(crate) drop_left: u32,
    pub(crate) dup_left: u32,
    pub(crate) flip_left: u32,
    pub(crate) wrong_hash_left: u32,
    /// Pairs still to swap.
    pub(crate) reorder_left: u32,
    /// A sample is held back (to be sent after the next one).
    pub(crate) holding: bool,
    /// Cycles of restart downtime left (0 = running).
    pub(crate) restart_left: u64,
    /// The restarted process comes up at the next cycle that is not down.
    pub(crate) coming_up: bool,
    pub(crate) bad: [Option<ActiveBad>; MAX_ACTIVE_BAD],
}

impl Pending {
    /// A restarted process forgets every stream fault in progress.
    pub(crate) fn clear_stream(&mut self) {
        *self = Self::default();
    }
}

impl DriveSim {
    pub(crate) fn inject_faults(&mut self, t: f64) -> Option<i32> {
        let mut exit = None;
        let period = self.scenario.period_s;
        while let Some(f) = self.scenario.faults.get(self.next_fault).copied() {
            if f.at_s > t + 1e-12 {
                break;
            }
            self.next_fault += 1;
            let p = &mut self.faults;
            match f.kind {
                FaultKind::CutCable { cable } | FaultKind::ReleaseCounterweight { cable } => {
                    self.plant.cut_cable(cable);
                    if matches!(f.kind, FaultKind::ReleaseCounterweight { .. }) {
                        // the drive released it: its controller no longer counts its force
                        if let Some(r) = self.released.get_mut(cable) {
                            *r = true;
                        }
                    }
                    if self.truth.cuts.len() < self.truth.cuts.capacity() {
                        self.truth.cuts.push(CutEvent {
                            cable,
                            at_s: t,
                            first_seq_after: self.seq + 1,
                        });
                    }
                }
                FaultKind::SlipCable { cable, factor } => self.plant.set_slip(cable, factor),
                FaultKind::TorqueBias { cable, bias_nm } => {
                    self.plant.set_torque_bias(cable, bias_nm);
                }
                FaultKind::BadValue {
                    field,
                    cable,
                    value,
                    count,
                } => {
                    if let Some(slot) = p.bad.iter_mut().find(|s| s.is_none()) {
                        *slot = Some(ActiveBad {
                            field,
                            cable,
                            value,
                            left: count,
                        });
                    }
                }
                FaultKind::Stall { duration_s } => {
                    p.stall_left += (duration_s / period).round().max(1.0) as u64;
                }
                FaultKind::Drop { count } => p.drop_left += count,
                FaultKind::Duplicate { count } => p.dup_left += count,
                FaultKind::Reorder { count } => p.reorder_left += count,
                FaultKind::BitFlip { count } => p.flip_left += count,
                FaultKind::WrongConfigHash { count } => p.wrong_hash_left += count,
                FaultKind::NewSession => {
                    self.session_id = nonzero(self.rng.random::<u64>());
                    self.truth.session_id = self.session_id;
                    self.seq = 0;
                }
                FaultKind::Restart { duration_s } => {
                    let cycles = (duration_s / period).round() as u64;
                    if cycles == 0 {
                        self.come_up(t);
                    } else {
                        // the process is gone: motors off, fail-safe brakes hold the drums
                        self.faults.clear_stream();
                        self.faults.restart_left = cycles;
                        self.faults.coming_up = true;
                        self.plant.set_brake(true);
                    }
                }
                FaultKind::Exit { exit_code } => exit = Some(exit_code),
            }
        }
        exit
    }

    /// Sequence number, sample and publishing action for this cycle's measurement:
    /// `(publish, late, held)` with `late` = also send the sample held last cycle, `held` =
    /// this cycle's sample was held back (it goes out next cycle).
    pub(crate) fn publish(
        &mut self,
        t_mono_ns: u64,
        out: &mut EncoderSample,
    ) -> (Publish, bool, bool) {
        let p = &mut self.faults;
        if p.stall_left > 0 {
            p.stall_left -= 1;
            return (Publish::Skip, false, false);
        }
        let late = p.holding;
        p.holding = false;
        self.seq += 1;
        self.write_sample(t_mono_ns, out);
        let p = &mut self.faults;
        let publish = if p.drop_left > 0 {
            p.drop_left -= 1;
            Publish::Skip
        } else if p.dup_left > 0 {
            p.dup_left -= 1;
            Publish::SendTwice
        } else if p.reorder_left > 0 && !late {
            p.reorder_left -= 1;
            p.holding = true;
            self.held = *out;
            Publish::Skip
        } else {
            Publish::Send
        };
        (publish, late, self.faults.holding)
    }
}
