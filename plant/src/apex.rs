//! The Poincare section: the flight apex state without the horizontal
//! position (SPEC section 4), 15 numbers, in f64. The section itself (its
//! components, their order and names) is [`canid_shared::apex`], the one
//! definition the firmware and the mesh table use too.

/// Number of apex-state components: x without x1.
pub use canid_shared::apex::APEX_DIM;

/// An apex state with named components (SI units, absolute angles), in the
/// simulator's f64; [`to_state`](canid_shared::ApexState::to_state) and
/// [`from_state`](canid_shared::ApexState::from_state) convert to and from
/// its [`State`](crate::model::State).
pub type ApexState = canid_shared::apex::ApexState<f64>;
