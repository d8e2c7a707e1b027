//! Flat ground at y = 0 with gaps `[start, start + width)`.

/// One gap in the ground.
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct Gap {
    /// Near edge, m (world x).
    pub start: f64,
    /// Width, m.
    pub width: f64,
}

impl Gap {
    /// Far edge, m.
    pub fn end(&self) -> f64 {
        self.start + self.width
    }

    /// True when `x` lies in `[start, end)`.
    pub fn contains(&self, x: f64) -> bool {
        x >= self.start && x < self.end()
    }
}

/// Ground between two gaps narrower than this, m, is no ground: the gaps
/// are one (1 mm, far below a toe's footprint and the codec's resolution).
pub const TOUCHING: f64 = 1e-3;
/// The ground: flat, with gaps sorted by their near edge.
#[derive(Debug, Clone, Default, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct Terrain {
    gaps: Vec<Gap>,
}

impl Terrain {
    /// Flat ground without gaps.
    pub fn flat() -> Terrain {
        Terrain::default()
    }

    /// Ground with these gaps, sorted by near edge. Gaps that overlap or
    /// touch (within [`TOUCHING`]) are one hole and become one gap: the
    /// terrain sensor reports gaps one per message, and two touching gaps
    /// reported apart would show the planner a far edge with no ground
    /// behind it (the firmware merges such reports too).
    pub fn with_gaps(mut gaps: Vec<Gap>) -> Terrain {
        gaps.sort_by(|a, b| a.start.total_cmp(&b.start));
        let mut merged: Vec<Gap> = Vec::with_capacity(gaps.len());
        for gap in gaps {
            match merged.last_mut() {
                Some(last) if gap.start <= last.end() + TOUCHING => {
                    let end = last.end().max(gap.end());
                    last.width = end - last.start;
                }
                _ => merged.push(gap),
            }
        }
        Terrain { gaps: merged }
    }

    /// The gaps.
    pub fn gaps(&self) -> &[Gap] {
        &self.gaps
    }

    /// The gap containing `x`, if any.
    pub fn gap_at(&self, x: f64) -> Option<Gap> {
        self.gaps.iter().copied().find(|g| g.contains(x))
    }

    /// The first gap whose far edge is still ahead of `x`.
    pub fn next_gap(&self, x: f64) -> Option<Gap> {
        self.gaps_ahead(x).next().map(|(_, g)| g)
    }

    /// The gaps whose far edge is still ahead of `x`, in order, each with
    /// its index in [`Terrain::gaps`] (the terrain sensor numbers gaps so).
    pub fn gaps_ahead(&self, x: f64) -> impl Iterator<Item = (usize, Gap)> + '_ {
        self.gaps
            .iter()
            .copied()
            .enumerate()
            .skip_while(move |(_, g)| g.end() <= x)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn gaps_are_half_open_and_found_in_order() {
        let t = Terrain::with_gaps(vec![
            Gap {
                start: 3.0,
                width: 0.2,
            },
            Gap {
                start: 1.0,
                width: 0.5,
            },
        ]);
        assert!(t.gap_at(1.0).is_some());
        assert!(t.gap_at(1.5).is_none());
        assert_eq!(t.next_gap(0.0).map(|g| g.start), Some(1.0));
        assert_eq!(t.next_gap(1.6).map(|g| g.start), Some(3.0));
        assert!(t.next_gap(3.3).is_none());
        let ahead: Vec<_> = t.gaps_ahead(1.6).map(|(i, g)| (i, g.start)).collect();
        assert_eq!(ahead, [(1, 3.0)]);
        assert_eq!(t.gaps_ahead(0.0).count(), 2);
    }

    #[test]
    fn touching_and_overlapping_gaps_are_one_hole() {
        let gap = |start, width| Gap { start, width };
        let t = Terrain::with_gaps(vec![
            gap(1.4, 0.2),
            gap(1.2, 0.2),
            gap(2.0, 0.3),
            gap(2.1, 0.1),
        ]);
        assert_eq!(t.gaps().len(), 2);
        assert_eq!(t.gaps()[0].start, 1.2);
        assert!((t.gaps()[0].end() - 1.6).abs() < 1e-12);
        assert!((t.gaps()[1].end() - 2.3).abs() < 1e-12);
        // A strip of ground wider than TOUCHING stays.
        let t = Terrain::with_gaps(vec![gap(1.2, 0.2), gap(1.41, 0.2)]);
        assert_eq!(t.gaps().len(), 2);
    }
}
