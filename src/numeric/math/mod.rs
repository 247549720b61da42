//! Mathematics both sides use: reference frames and angle arithmetic ([`frames`]) and the fast
//! kernels ([`fastmath`]: ln, exp, |x|^γ, tanh, branch-free min/max).

pub mod fastmath;
pub mod frames;
