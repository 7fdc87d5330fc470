//! Abstract inputs: pairs `(u, tau)` of an input held for a timestep.

use crate::geometry::Hyperbox;
use crate::system::Input;

/// An abstract input: an index into an [`ActionSet`].
#[derive(
    Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash, serde::Serialize, serde::Deserialize,
)]
pub struct ActionId(pub u32);

impl ActionId {
    pub fn index(self) -> usize {
        self.0 as usize
    }
}

/// Why an input grid could not be built.
#[derive(Debug, thiserror::Error, PartialEq)]
pub enum InputGridError {
    #[error("input dimension {dim}: step {step} must be positive and finite")]
    BadStep { dim: usize, step: f64 },
    #[error("input dimension {dim}: count must be at least 1")]
    ZeroCount { dim: usize },
    #[error("input dimension {dim}: no grid point of step {step} lies in [{lower}, {upper}]")]
    NoPoint {
        dim: usize,
        step: f64,
        lower: f64,
        upper: f64,
    },
    #[error("the input grid has {0} points, too many")]
    TooMany(u128),
    #[error("input dimension {dim}: the list of values is empty")]
    EmptyList { dim: usize },
    #[error("input dimension {dim}: {value} is not in the input interval [{lower}, {upper}]")]
    OutsideBox {
        dim: usize,
        value: f64,
        lower: f64,
        upper: f64,
    },
    #[error("input dimension {dim}: {value} is listed twice")]
    Repeated { dim: usize, value: f64 },
}

/// Checks an explicit list of values of one input dimension: not empty, every value in
/// the input interval, none twice.
pub fn check_input_list(
    dim: usize,
    lower: f64,
    upper: f64,
    values: &[f64],
) -> Result<(), InputGridError> {
    if values.is_empty() {
        return Err(InputGridError::EmptyList { dim });
    }
    for (k, &value) in values.iter().enumerate() {
        if !(value.is_finite() && lower <= value && value <= upper) {
            return Err(InputGridError::OutsideBox {
                dim,
                value,
                lower,
                upper,
            });
        }
        if values[..k].contains(&value) {
            return Err(InputGridError::Repeated { dim, value });
        }
    }
    Ok(())
}

/// How the input values along one dimension are laid out.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum InputSpacing {
    /// The points `centre + k * step` (k an integer) that lie in the input interval, `centre`
    /// the interval's midpoint: `[-1, 1]` at step 0.3 gives -0.9, -0.6, ..., 0.9.
    Step(f64),
    /// The midpoints of `count` equal cells of the interval: `[-1, 1]` with 4 gives
    /// -0.75, -0.25, 0.25, 0.75.
    Count(u32),
}

/// The values of one input dimension.
pub fn input_values(
    dim: usize,
    lower: f64,
    upper: f64,
    spacing: InputSpacing,
) -> Result<Vec<f64>, InputGridError> {
    match spacing {
        InputSpacing::Step(step) => {
            if !(step.is_finite() && step > 0.0) {
                return Err(InputGridError::BadStep { dim, step });
            }
            let centre = 0.5 * (lower + upper);
            // A relative slack keeps the endpoints of [-6, 6] at step 0.3.
            let k = ((upper - centre) / step * (1.0 + 1e-12)).floor();
            if k > 1e7 {
                return Err(InputGridError::TooMany(k as u128));
            }
            let k = k as i64;
            let values: Vec<f64> = (-k..=k)
                .map(|j| (centre + j as f64 * step).clamp(lower, upper))
                .collect();
            if values.is_empty() {
                return Err(InputGridError::NoPoint {
                    dim,
                    step,
                    lower,
                    upper,
                });
            }
            Ok(values)
        }
        InputSpacing::Count(count) => {
            if count == 0 {
                return Err(InputGridError::ZeroCount { dim });
            }
            let width = (upper - lower) / f64::from(count);
            Ok((0..count)
                .map(|j| lower + (f64::from(j) + 0.5) * width)
                .collect())
        }
    }
}

/// The action set: every input of a grid combined with every timestep. Actions of one input
/// are contiguous (`action = input * timesteps + timestep`), so a builder integrates each
/// input once and reads all its timesteps on the way.
#[derive(Clone, Debug, PartialEq)]
pub struct ActionSet<const M: usize> {
    inputs: Vec<Input<M>>,
    timesteps: Vec<f64>,
}

impl<const M: usize> ActionSet<M> {
    /// The product of the per-dimension input values, dimension 0 fastest.
    pub fn grid(
        input_box: &Hyperbox<M>,
        spacing: &[InputSpacing; M],
        timesteps: Vec<f64>,
    ) -> Result<Self, InputGridError> {
        let mut axes: [Vec<f64>; M] = std::array::from_fn(|_| Vec::new());
        for (dim, &spacing) in spacing.iter().enumerate() {
            axes[dim] = input_values(dim, input_box.lower[dim], input_box.upper[dim], spacing)?;
        }
        Self::product(&axes, timesteps)
    }

    /// The product of the given values per input dimension, dimension 0 fastest.
    pub fn product(axes: &[Vec<f64>; M], timesteps: Vec<f64>) -> Result<Self, InputGridError> {
        let total: u128 = axes.iter().map(|a| a.len() as u128).product();
        if total > 1 << 24 {
            return Err(InputGridError::TooMany(total));
        }
        let inputs = (0..total as usize)
            .map(|mut k| {
                std::array::from_fn(|dim| {
                    let v = axes[dim][k % axes[dim].len()];
                    k /= axes[dim].len();
                    v
                })
            })
            .collect();
        Ok(Self { inputs, timesteps })
    }

    pub fn new(inputs: Vec<Input<M>>, timesteps: Vec<f64>) -> Self {
        Self { inputs, timesteps }
    }

    pub fn inputs(&self) -> &[Input<M>] {
        &self.inputs
    }

    pub fn timesteps(&self) -> &[f64] {
        &self.timesteps
    }

    pub fn len(&self) -> usize {
        self.inputs.len() * self.timesteps.len()
    }

    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    pub fn action(&self, input: usize, timestep: usize) -> ActionId {
        ActionId((input * self.timesteps.len() + timestep) as u32)
    }

    /// `(input index, timestep index)` of an action.
    pub fn split(&self, a: ActionId) -> (usize, usize) {
        let t = self.timesteps.len();
        (a.index() / t, a.index() % t)
    }

    pub fn input(&self, a: ActionId) -> &Input<M> {
        &self.inputs[self.split(a).0]
    }

    pub fn timestep(&self, a: ActionId) -> f64 {
        self.timesteps[self.split(a).1]
    }

    pub fn ids(&self) -> impl Iterator<Item = ActionId> + use<M> {
        (0..self.len() as u32).map(ActionId)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn step_grids_are_centred_and_include_endpoints_on_the_lattice() {
        let v = input_values(0, -1.0, 1.0, InputSpacing::Step(0.3)).unwrap();
        assert_eq!(v.len(), 7);
        assert!((v[0] + 0.9).abs() < 1e-12 && (v[6] - 0.9).abs() < 1e-12);
        assert_eq!(
            input_values(0, -6.0, 6.0, InputSpacing::Step(0.3))
                .unwrap()
                .len(),
            41
        );
        assert_eq!(
            input_values(0, -6.0, 6.0, InputSpacing::Step(1.5))
                .unwrap()
                .len(),
            9
        );
        let c = input_values(0, -1.0, 1.0, InputSpacing::Count(4)).unwrap();
        assert_eq!(c, vec![-0.75, -0.25, 0.25, 0.75]);
    }

    #[test]
    fn actions_of_one_input_are_contiguous() {
        let b = Hyperbox::new([-1.0, -1.0], [1.0, 1.0]).unwrap();
        let set = ActionSet::grid(
            &b,
            &[InputSpacing::Count(4), InputSpacing::Count(4)],
            vec![0.2, 0.5, 0.8],
        )
        .unwrap();
        assert_eq!(set.len(), 48);
        let a = set.action(5, 2);
        assert_eq!(set.split(a), (5, 2));
        assert_eq!(set.timestep(a), 0.8);
        assert_eq!(set.input(a), &[-0.25, -0.25]);
        assert_eq!(set.input(set.action(2, 0)), &[0.25, -0.75]);
    }
}
