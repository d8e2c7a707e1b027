//! The gaps a plan crosses: the next one the terrain sensor reports and,
//! when it sees it, the one after it (protocol version 3's TerrainBeyond).
//!
//! A plan for the next gap alone ends as soon as the rear hip is past its
//! far edge, wherever that leaves the robot for a gap that follows a step
//! or two later. On the off-grid set's two-gap cases, about a quarter fell,
//! every one in the second gap, seen only once the rear hip had passed the
//! first (one or two steps too late to set up for it): docs/planner.md,
//! "Two gaps, once per gap, aged terrain, planning from 2.2 m".

/// Most gaps one plan crosses.
pub const MAX_GAPS: usize = 2;

/// Ground between two reported gaps narrower than this, m, is no ground:
/// the two are one hole (the codec's resolution is 1 mm, and a toe needs
/// far more than that to stand on).
pub const TOUCHING: f32 = 1e-3;

/// One gap, `[near_edge, far_edge)`, relative to the rear hip at the start
/// apex, m.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Gap {
    /// Near edge.
    pub near_edge: f32,
    /// Far edge (near edge + width).
    pub far_edge: f32,
}

/// The gaps to cross, in order along x, none touching another.
#[derive(Debug, Clone, Copy)]
pub struct GapTask {
    gaps: [Gap; MAX_GAPS],
    count: u8,
}

impl PartialEq for GapTask {
    /// Two tasks are equal when their gaps are (the unused slots aside).
    fn eq(&self, other: &GapTask) -> bool {
        self.gaps() == other.gaps()
    }
}

impl GapTask {
    /// One gap `[near_edge, far_edge)`.
    pub const fn new(near_edge: f32, far_edge: f32) -> GapTask {
        let gap = Gap {
            near_edge,
            far_edge,
        };
        GapTask {
            gaps: [gap; MAX_GAPS],
            count: 1,
        }
    }

    /// No gap ahead any more: every foothold clears it, and every hip
    /// position is past it (the navigator steers back to a goal so).
    pub const fn behind() -> GapTask {
        GapTask::new(f32::NEG_INFINITY, f32::NEG_INFINITY)
    }

    /// This task and the gap `next` after it. A gap that starts before the
    /// last one's far edge (plus [`TOUCHING`]) overlaps or touches it, and
    /// the two become one hole, their union: a far edge with no ground
    /// behind it would let the planner put a toe there. (A gap reported
    /// wholly before the last one is a sensor fault the firmware drops
    /// before it gets here; given one, the union is the safe side: the
    /// ground between is taken for gap.) With [`MAX_GAPS`] gaps already,
    /// `next` is left out (the task is then the first gaps only; a later
    /// apex sees the rest).
    pub fn then(mut self, next: Gap) -> GapTask {
        let last = &mut self.gaps[self.count as usize - 1];
        if next.near_edge <= last.far_edge + TOUCHING {
            last.near_edge = last.near_edge.min(next.near_edge);
            last.far_edge = last.far_edge.max(next.far_edge);
        } else if (self.count as usize) < MAX_GAPS {
            self.gaps[self.count as usize] = next;
            self.count += 1;
        }
        self
    }

    /// The gaps, in order.
    pub fn gaps(&self) -> &[Gap] {
        &self.gaps[..self.count as usize]
    }

    /// The first gap's near edge.
    pub fn near_edge(&self) -> f32 {
        self.gaps[0].near_edge
    }

    /// The last gap's far edge: a plan ends with the rear hip past it.
    pub fn far_edge(&self) -> f32 {
        self.gaps[self.count as usize - 1].far_edge
    }

    /// The first gap alone.
    pub fn first(&self) -> GapTask {
        GapTask::new(self.gaps[0].near_edge, self.gaps[0].far_edge)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn gap(near_edge: f32, far_edge: f32) -> Gap {
        Gap {
            near_edge,
            far_edge,
        }
    }

    #[test]
    fn a_second_gap_is_kept_apart_and_the_far_edge_is_the_last() {
        let task = GapTask::new(1.0, 1.2).then(gap(2.0, 2.3));
        assert_eq!(task.gaps(), &[gap(1.0, 1.2), gap(2.0, 2.3)]);
        assert_eq!((task.near_edge(), task.far_edge()), (1.0, 2.3));
        assert_eq!(task.first(), GapTask::new(1.0, 1.2));
    }

    #[test]
    fn touching_or_overlapping_gaps_become_one_hole() {
        // Touching within 1 mm, overlapping, and (a bad report) one that
        // starts before the first: each is the union.
        for (next, union) in [
            (gap(1.2005, 1.4), gap(1.0, 1.4)),
            (gap(1.1, 1.5), gap(1.0, 1.5)),
            (gap(0.8, 1.1), gap(0.8, 1.2)),
        ] {
            let task = GapTask::new(1.0, 1.2).then(next);
            assert_eq!(task.gaps(), &[union], "{next:?}");
        }
        // A strip of ground wider than TOUCHING stays.
        assert_eq!(GapTask::new(1.0, 1.2).then(gap(1.21, 1.4)).gaps().len(), 2);
        // Equal tasks compare equal whatever the unused slot holds.
        let merged = GapTask::new(1.0, 1.2).then(gap(1.1, 1.5));
        assert_eq!(merged, GapTask::new(1.0, 1.5));
    }

    #[test]
    fn a_third_gap_is_left_for_a_later_apex() {
        let task = GapTask::new(1.0, 1.2)
            .then(gap(2.0, 2.2))
            .then(gap(3.0, 3.2));
        assert_eq!(task.gaps().len(), MAX_GAPS);
        assert_eq!(task.far_edge(), 2.2);
        // but one touching the last still widens it.
        let task = GapTask::new(1.0, 1.2)
            .then(gap(2.0, 2.2))
            .then(gap(2.2, 2.4));
        assert_eq!(task.far_edge(), 2.4);
    }
}
