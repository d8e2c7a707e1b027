//! The controller sequences the planner does not plan (beyond the paper):
//! a [`SequenceRule`] (a controller not soon after another) and exact
//! sequences such as [`BASIN_FALLS`], both counting the steps that ran
//! before the search. The planner asks once per expansion which
//! controllers they rule out after a node's last steps
//! ([`ControllerMask::excluded`]).

/// How many steps back a [`SequenceRule`] looks: the firmware reports the
/// controllers of this many steps in its apex observation, and the planner
/// counts them with its own path's.
pub const RECENT_STEPS: usize = 3;

/// A controller the planner does not put within `within` steps after
/// another, counting the steps that ran before the search (the
/// firmware reports them in its apex observation, the navigator passes them
/// on with [`Planner::set_recent_controllers`]). Controllers are the mesh
/// table's indices, which are the [`ControllerId`] indices for both of our
/// sets; they mean other controllers on the 4-DOF mesh, so the rule stays
/// off there ([`PlannerConfig::four_dof`]).
///
/// [`ControllerId`]: canid_shared::ControllerId
/// [`Planner::set_recent_controllers`]: crate::planner::Planner::set_recent_controllers
/// [`PlannerConfig::four_dof`]: crate::planner::PlannerConfig::four_dof
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct SequenceRule {
    /// The earlier controller.
    pub after: u8,
    /// The later one.
    pub then: u8,
    /// 1: not right after `after`; 2: nor with one step between; 3: nor
    /// with two (the planner knows [`RECENT_STEPS`] steps back: larger
    /// values act as 3, 0 forbids nothing).
    pub within: u8,
}

/// The default rule: `fl-5` (index 4) not within three steps after
/// `fl+10` (index 7). The table cannot see this fall: its transitions are
/// one step long, sampled from a node's cell, and the fall comes a step or
/// more after `fl-5`. The primary gait's basin study shows it from the
/// limit cycle: `fl+10, fl-5` is the one maneuver pair that falls, and
/// among the 4096 sequences of four steps, of those that end with `fl-5`
/// 16, 13 and 18 of 64 fall with `fl+10` one, two and three steps before
/// it, against 11 of 343 with no `fl+10` in those three steps (and at
/// most 12 of 64 for any other earlier controller at any of the three
/// places). The window is where the basin study stops telling `fl+10` from
/// the rest, not a fit to the gap sweep: the sweeps' falls showed it too
/// (with a window of two, the committed table's replanning fell after the
/// gap with `fl+10, f+2, rl+5, fl-5`, and steering back after the gap
/// chose `fl-5` three steps after `fl+10` in each of its 29 new falls).
pub const FL5_AFTER_FL10: SequenceRule = SequenceRule {
    after: 7,
    then: 4,
    within: 3,
};

impl SequenceRule {
    /// True when `after` is among the last `within` of the steps `recent`
    /// (the last first): `then` may not come next.
    pub fn holds_after(&self, recent: &[u8; RECENT_STEPS]) -> bool {
        recent
            .iter()
            .take(usize::from(self.within))
            .any(|&c| c == self.after)
    }

    /// True when controller `u` may not follow the steps `recent` (the
    /// last first).
    pub fn forbids(&self, u: usize, recent: &[u8; RECENT_STEPS]) -> bool {
        u == usize::from(self.then) && self.holds_after(recent)
    }
}

/// The maneuver sequences of two to four steps after which the primary
/// gait's basin study (from the limit cycle, then 20 steps of u1, flat
/// ground) saw the robot fall, leaving out those with a shorter such
/// sequence among their first or their last steps (made by `cargo run
/// --release -p canid-mesh-tables --example basin_sequences -- 4`: the
/// one pair, 2 more of the 511 triples, 12 more of the 4095 four-step
/// sequences), as mesh-table indices of the extended set (on a table of
/// the paper's set, whose indices are the same seven, the sequences with
/// `fl+10` never match). The default planner does not complete one of
/// them ([`PlannerConfig::forbidden_sequences`]). The table cannot see
/// these falls: its transitions are one step long, each from its node's
/// cell, and the fall comes a step or more after the sequence's last. The
/// sweeps' falls show them from other starts too: off-grid cases that
/// replanning lost ran `rl-5, rl-5, fl+10, fl+10` and the front body
/// reached the ground in the next step (`fl+10` from the apex before falls
/// in a fresh apex map too, and the table's `fl+10` from that node failed
/// from none of its samples). [`FL5_AFTER_FL10`] stays: with this list
/// alone, replanning fell after the gap again on most tables of the window
/// study (`fl+10, f-2, rl+5, fl-5`, which does not fall from the limit
/// cycle, among them). The figures: docs/planner.md, "The basin study's
/// falling sequences".
///
/// [`PlannerConfig::forbidden_sequences`]: crate::planner::PlannerConfig::forbidden_sequences
pub const BASIN_FALLS: &[&[u8]] = &[
    &[7, 4],       // fl+10, fl-5
    &[4, 7, 7],    // fl-5, fl+10, fl+10
    &[1, 3, 4],    // rl+5, fl+5, fl-5
    &[7, 6, 3, 4], // fl+10, f-2, fl+5, fl-5
    &[7, 6, 2, 7], // fl+10, f-2, rl-5, fl+10
    &[7, 1, 1, 4], // fl+10, rl+5, rl+5, fl-5
    &[7, 0, 3, 4], // fl+10, u1, fl+5, fl-5
    &[3, 5, 1, 4], // fl+5, f+2, rl+5, fl-5
    &[3, 1, 7, 7], // fl+5, rl+5, fl+10, fl+10
    &[4, 0, 7, 7], // fl-5, u1, fl+10, fl+10
    &[1, 7, 6, 4], // rl+5, fl+10, f-2, fl-5
    &[1, 4, 3, 4], // rl+5, fl-5, fl+5, fl-5
    &[1, 4, 1, 4], // rl+5, fl-5, rl+5, fl-5
    &[2, 6, 7, 7], // rl-5, f-2, fl+10, fl+10
    &[2, 1, 3, 7], // rl-5, rl+5, fl+5, fl+10
];

// Each BASIN_FALLS entry is 2 to RECENT_STEPS + 1 steps long: a longer one
// could never match (the planner remembers RECENT_STEPS steps), and one of
// a single step would forbid its controller outright. Checked when the
// crate builds (a caller's own forbidden_sequences is not).
const _: () = {
    let mut i = 0;
    while i < BASIN_FALLS.len() {
        let n = BASIN_FALLS[i].len();
        assert!(
            n >= 2 && n <= RECENT_STEPS + 1,
            "a BASIN_FALLS entry is not 2 to RECENT_STEPS + 1 steps long"
        );
        i += 1;
    }
};

/// A set of mesh-table controller indices (0 to 255, a bit each).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct ControllerMask([u64; 4]);

impl ControllerMask {
    /// Adds controller `u` (a `u8`, as sequences and rules hold them).
    pub fn insert(&mut self, u: u8) {
        self.0[usize::from(u / 64)] |= 1 << (u % 64);
    }

    /// True when controller `u` is in the set (a `usize`, as the planner
    /// counts controllers; none from 256 on is).
    pub fn contains(&self, u: usize) -> bool {
        u < 256 && self.0[u / 64] >> (u % 64) & 1 == 1
    }

    /// The controllers that may not follow the steps `recent` (the last
    /// first; `u8::MAX` where none is known): `rule`'s `then` when its
    /// `after` is among the last `within` steps, and the last step of each
    /// of `sequences` whose earlier steps are the last ones run. A
    /// sequence longer than [`RECENT_STEPS`] + 1 never matches, an empty
    /// one never does either, and one of a single step always excludes its
    /// controller.
    pub fn excluded(
        rule: Option<SequenceRule>,
        sequences: &[&[u8]],
        recent: &[u8; RECENT_STEPS],
    ) -> ControllerMask {
        let mut mask = ControllerMask::default();
        if let Some(rule) = rule.filter(|r| r.holds_after(recent)) {
            mask.insert(rule.then);
        }
        for sequence in sequences {
            if let Some((&last, before)) = sequence.split_last() {
                if before.len() <= RECENT_STEPS
                    && before.iter().rev().zip(recent).all(|(a, b)| a == b)
                {
                    mask.insert(last);
                }
            }
        }
        mask
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The per-controller checks the planner made before the mask.
    fn completes_any(sequences: &[&[u8]], recent: &[u8; RECENT_STEPS], u: usize) -> bool {
        sequences.iter().any(|s| match s.split_last() {
            Some((&last, before)) => {
                last as usize == u
                    && before.len() <= RECENT_STEPS
                    && before.iter().rev().zip(recent).all(|(a, b)| a == b)
            }
            None => false,
        })
    }

    #[test]
    fn the_mask_rules_out_what_the_per_controller_checks_did() {
        // Every history of three steps over the extended set, an index
        // beyond the first word and "none known"; every controller; rules
        // of every window; the basin list and one with odd entries (one
        // step, too long, empty, high indices).
        let values: [u8; 10] = [0, 1, 2, 3, 4, 5, 6, 7, 70, u8::MAX];
        let odd: &[&[u8]] = &[&[70], &[3, 200], &[70, 7, 1, 4, 2], &[], &[u8::MAX, 5]];
        let mut rules = vec![None];
        for within in 0..=4 {
            for (after, then) in [(7, 4), (70, 200), (u8::MAX, 1)] {
                rules.push(Some(SequenceRule {
                    after,
                    then,
                    within,
                }));
            }
        }
        let mut excluded = 0;
        for sequences in [BASIN_FALLS, odd] {
            for &rule in &rules {
                for &a in &values {
                    for &b in &values {
                        for &c in &values {
                            let recent = [a, b, c];
                            let mask = ControllerMask::excluded(rule, sequences, &recent);
                            for u in 0..260 {
                                let old = rule.is_some_and(|r| r.forbids(u, &recent))
                                    || completes_any(sequences, &recent, u);
                                assert_eq!(mask.contains(u), old, "{rule:?} {recent:?} then {u}");
                                excluded += usize::from(old);
                            }
                        }
                    }
                }
            }
        }
        // The comparison saw exclusions, not only empty masks.
        assert!(excluded > 1000, "{excluded}");
    }

    #[test]
    fn a_rule_holds_within_its_window_only() {
        // fl+10 (7) at each place of the history, every window.
        for within in 0..=4u8 {
            let rule = SequenceRule {
                after: 7,
                then: 4,
                within,
            };
            for place in 0..RECENT_STEPS {
                let mut recent = [0; RECENT_STEPS];
                recent[place] = 7;
                let inside = place < usize::from(within);
                assert_eq!(rule.holds_after(&recent), inside, "{within} {place}");
                assert_eq!(rule.forbids(4, &recent), inside, "{within} {place}");
                assert!(!rule.forbids(3, &recent));
            }
            assert!(!rule.holds_after(&[0; RECENT_STEPS]));
        }
    }

    #[test]
    fn a_mask_holds_every_index_and_nothing_else() {
        let mut mask = ControllerMask::default();
        for u in [0u8, 63, 64, 200, 255] {
            mask.insert(u);
        }
        for u in 0..300 {
            assert_eq!(mask.contains(u), [0, 63, 64, 200, 255].contains(&u), "{u}");
        }
    }

    #[test]
    fn sequences_the_planner_cannot_see_never_match() {
        let too_long: &[&[u8]] = &[&[1, 2, 3, 4, 5], &[]];
        for recent in [[4, 3, 2], [3, 2, 1], [u8::MAX; 3]] {
            assert_eq!(
                ControllerMask::excluded(None, too_long, &recent),
                ControllerMask::default()
            );
        }
        // The same sequence one step shorter matches.
        let mask = ControllerMask::excluded(None, &[&[2, 3, 4, 5]], &[4, 3, 2]);
        assert!(mask.contains(5));
    }
}
