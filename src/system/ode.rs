//! A system written as equations ([`crate::equations`]): the vector field is a compiled
//! tape with its input-only terms computed once per input, and the growth bound, the field
//! enclosure and the invariant dimensions are derived from the equations.
//!
//! Over any box inside the state box X the enclosures are defined and bounded: the
//! experiment file's check refuses equations for which they are not over X and the input
//! box. Outside X (a reach tube that leaves it under `ignore`) an enclosure may fail; then
//! the bound is infinite, and the pair's successors leave X, which makes it unavailable:
//! conservative, never unsound.

use super::{
    ControlSystem, GrowthMatrix, Input, State, Uncertainty, classical_rk4_increment,
    rk4_steps_by_increments,
};
use crate::equations::Model;
use crate::equations::compiled::CompiledTape;
use crate::equations::eval::eval;
use crate::equations::expr::Expr;
use crate::equations::expr::Var;
use crate::equations::start_terms::split_start;
use crate::equations::tape::{MAX_TERMS, Tape};
use crate::equations::taylor::TaylorTape;
use crate::geometry::Hyperbox;
use crate::interval::Interval;
use std::sync::{Arc, OnceLock};

/// A system of `N` states and `M` inputs given by equations.
#[derive(Clone, Debug)]
pub struct Ode<const N: usize, const M: usize> {
    model: Arc<Model>,
    tape: Arc<Tape>,
    /// The tape as machine code, which computes what the tape does bit for bit; `None`
    /// where the host has no code generator (the tape is interpreted then).
    compiled: Option<Arc<CompiledTape>>,
    invariant: [bool; N],
    uncertainty: Uncertainty<N>,
    /// The growth-bound matrix the file gives, entry by entry over the inputs.
    given: Option<Arc<Vec<Vec<Expr>>>>,
    /// The closed-form flow the file gives (its time the input after the system's own).
    flow: Option<Arc<FlowCode>>,
    /// The field for validated integration, made the first time a validated build asks
    /// (no other build needs it).
    taylor: Arc<OnceLock<TaylorTape>>,
}

/// A closed-form flow as tapes, and as machine code where the host has a code generator:
/// what it computes of the start alone, once per start ([`split_start`]), and the rest,
/// which reads those values as states after the system's own, at every time.
#[derive(Debug)]
struct FlowCode {
    /// The start tape and the number of values it computes.
    start: Option<(Code, usize)>,
    at_time: Code,
}

/// A tape and its machine code.
#[derive(Debug)]
struct Code {
    tape: Tape,
    compiled: Option<CompiledTape>,
}

impl Code {
    fn new(exprs: &[Expr], states: usize, inputs: usize) -> Self {
        let tape = Tape::new(exprs);
        Self {
            compiled: CompiledTape::field_only(&tape, states, inputs).ok(),
            tape,
        }
    }

    /// The values at `x` (the states, then the start values where the tape reads them),
    /// written to `out`.
    fn eval(&self, x: &[f64], u: &[f64], terms: &[f64; MAX_TERMS], out: &mut [f64]) {
        match &self.compiled {
            Some(code) => code.eval(x, u, terms, out),
            None => self.tape.eval(x, u, terms, out),
        }
    }
}

/// At most this many states and start values a flow's tape reads; a flow with more start
/// values is evaluated whole at every time.
const MAX_FLOW_STATES: usize = 32;

/// The flow of one input at a list of times: each time's input (the system's, then `t`)
/// and the flow's terms that depend on them alone, computed once for every start state, and
/// the input-only terms of what the flow computes of the start.
#[derive(Clone, Debug)]
pub struct OdePass {
    at: Vec<(Vec<f64>, [f64; MAX_TERMS])>,
    start_terms: [f64; MAX_TERMS],
}

/// The input and its input-only terms.
#[derive(Clone, Copy, Debug)]
pub struct OdeTerms<const M: usize> {
    u: Input<M>,
    terms: [f64; MAX_TERMS],
}

impl<const N: usize, const M: usize> Ode<N, M> {
    /// The system of `model`, which has `N` states and `M` inputs.
    pub fn new(model: Model) -> Self {
        assert_eq!(
            (model.states.len(), model.inputs.len()),
            (N, M),
            "the dispatch instantiates the model's own dimensions"
        );
        let invariant = model.invariant_dims();
        let tape = Tape::new(&model.f);
        let flow = model.flow.as_ref().map(|flow| {
            let split = split_start(&flow.exprs, N, Var::Input(M));
            let k = split.start.len();
            Arc::new(if k == 0 || N + k > MAX_FLOW_STATES {
                FlowCode {
                    start: None,
                    at_time: Code::new(&flow.exprs, N, M + 1),
                }
            } else {
                FlowCode {
                    start: Some((Code::new(&split.start, N, M), k)),
                    at_time: Code::new(&split.flow, N + k, M + 1),
                }
            })
        });
        Self {
            flow,
            taylor: Arc::new(OnceLock::new()),
            compiled: CompiledTape::new(&tape, N, M).ok().map(Arc::new),
            tape: Arc::new(tape),
            invariant: std::array::from_fn(|i| invariant[i]),
            model: Arc::new(model),
            uncertainty: Uncertainty::none(),
            given: None,
        }
    }

    /// The same system with the file's growth-bound matrix, `N x N` expressions over the
    /// inputs, for the rows that use it.
    pub fn with_given_bound(mut self, entries: Vec<Vec<Expr>>) -> Self {
        assert!(
            entries.len() == N && entries.iter().all(|r| r.len() == N),
            "the plan checks the matrix's shape"
        );
        self.given = Some(Arc::new(entries));
        self
    }

    /// The same system under a disturbance and a measurement error.
    pub fn with_uncertainty(mut self, uncertainty: Uncertainty<N>) -> Self {
        self.uncertainty = uncertainty;
        self
    }

    pub fn model(&self) -> &Model {
        &self.model
    }
}

/// `out` read element by element. The compiled code writes each output with a store of its
/// own; read back one by one, each load is served from its store, where the wide load the
/// optimizer would make over two stores waits for both to reach the cache (which cost a
/// third of the pendulum's build).
#[inline]
fn read_each<const N: usize>(out: &[f64; N]) -> [f64; N] {
    // SAFETY: reads of the elements of an initialised array.
    std::array::from_fn(|i| unsafe { std::ptr::read_volatile(&out[i]) })
}

fn intervals<const K: usize>(b: &Hyperbox<K>) -> [Interval; K] {
    std::array::from_fn(|i| Interval::new(b.lower[i], b.upper[i]))
}

fn points<const K: usize>(u: &Input<K>) -> [Interval; K] {
    std::array::from_fn(|i| Interval::point(u[i]))
}

impl<const N: usize, const M: usize> ControlSystem<N, M> for Ode<N, M> {
    type InputTerms = OdeTerms<M>;
    type ExactPass = OdePass;

    fn name(&self) -> &'static str {
        "system of equations"
    }

    fn input_terms(&self, u: &Input<M>) -> OdeTerms<M> {
        OdeTerms {
            u: *u,
            terms: self.tape.terms(u),
        }
    }

    fn vector_field_with(&self, x: &State<N>, t: &OdeTerms<M>) -> State<N> {
        let mut out = [0.0; N];
        match &self.compiled {
            Some(code) => {
                code.eval(x, &t.u, &t.terms, &mut out);
                read_each(&out)
            }
            None => {
                self.tape.eval(x, &t.u, &t.terms, &mut out);
                out
            }
        }
    }

    fn rk4_increment(&self, x: &State<N>, t: &OdeTerms<M>, h: f64) -> State<N> {
        match &self.compiled {
            Some(code) => {
                let mut out = [0.0; N];
                code.rk4_increment(x, &t.u, &t.terms, h, &mut out);
                read_each(&out)
            }
            None => classical_rk4_increment(self, t, x, h),
        }
    }

    fn rk4_steps(&self, x: &State<N>, t: &OdeTerms<M>, h: f64, steps: u32) -> State<N> {
        match &self.compiled {
            Some(code) => {
                let mut out = [0.0; N];
                code.rk4_steps(x, &t.u, &t.terms, h, u64::from(steps), &mut out);
                read_each(&out)
            }
            None => rk4_steps_by_increments(self, t, x, h, steps),
        }
    }

    fn growth_bound(&self, u: &Input<M>, states: &Hyperbox<N>) -> GrowthMatrix<N> {
        match self.model.growth_bound(&intervals(states), &points(u)) {
            Ok(l) => GrowthMatrix::<N>::from_fn(|i, j| l[i][j]),
            Err(_) => GrowthMatrix::<N>::from_element(f64::INFINITY),
        }
    }

    fn given_growth_bound(&self, u: &Input<M>) -> Option<GrowthMatrix<N>> {
        let given = self.given.as_ref()?;
        Some(GrowthMatrix::<N>::from_fn(|i, j| {
            eval(&given[i][j], &[], u)
        }))
    }

    fn field_enclosure(&self, u: &Input<M>, region: &Hyperbox<N>) -> Hyperbox<N> {
        match self.model.field_enclosure(&intervals(region), &points(u)) {
            Ok(f) => Hyperbox {
                lower: std::array::from_fn(|i| f[i].lo),
                upper: std::array::from_fn(|i| f[i].hi),
            },
            Err(_) => Hyperbox {
                lower: [f64::NEG_INFINITY; N],
                upper: [f64::INFINITY; N],
            },
        }
    }

    fn invariant_dims(&self) -> [bool; N] {
        self.invariant
    }

    /// The file's flow, where it gives one: its input-and-time terms once per time.
    fn exact_pass(&self, terms: &OdeTerms<M>, times: &[f64]) -> Option<OdePass> {
        let flow = self.flow.as_ref()?;
        Some(OdePass {
            start_terms: flow
                .start
                .as_ref()
                .map_or([0.0; MAX_TERMS], |(s, _)| s.tape.terms(&terms.u)),
            at: times
                .iter()
                .map(|&t| {
                    let mut ut = terms.u.to_vec();
                    ut.push(t);
                    let terms = flow.at_time.tape.terms(&ut);
                    (ut, terms)
                })
                .collect(),
        })
    }

    fn exact_states(&self, pass: &OdePass, x0: &State<N>, out: &mut [State<N>]) {
        let flow = self.flow.as_ref().expect("a pass is made from the flow");
        let Some((first, _)) = pass.at.first() else {
            return;
        };
        // The start and what the flow computes of it alone, once for every time.
        let mut start = [0.0; MAX_FLOW_STATES];
        start[..N].copy_from_slice(x0);
        let k = flow.start.as_ref().map_or(0, |&(_, k)| k);
        if let Some((code, _)) = &flow.start {
            code.eval(x0, &first[..M], &pass.start_terms, &mut start[N..N + k]);
        }
        for (x, (ut, terms)) in out.iter_mut().zip(&pass.at) {
            let mut v = [0.0; N];
            flow.at_time.eval(&start[..N + k], ut, terms, &mut v);
            *x = read_each(&v);
        }
    }

    fn uncertainty(&self) -> Uncertainty<N> {
        self.uncertainty
    }

    fn taylor_tape(&self) -> Option<&TaylorTape> {
        Some(self.taylor.get_or_init(|| self.model.taylor_tape()))
    }
}
