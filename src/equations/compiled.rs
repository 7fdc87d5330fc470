//! A state tape compiled to machine code when the system is loaded, so that a system written
//! as equations evaluates its vector field as fast as the same field written in Rust: no
//! dispatch per operation, no slots in memory, one straight line of instructions.
//!
//! The compiled function computes what [`Tape::eval`] computes, bit for bit: the four
//! arithmetic operations, the square root and the absolute value are exact IEEE operations
//! in both, a comparison and a choice are exact, and every other function (the
//! trigonometry, `exp`, `powi`, `min`, ...) is a call to the very Rust function the
//! interpreter calls, but for a sine and a cosine of one argument, which are one call of
//! [`crate::special::sin_cos`] (the same values, tested). `tests/compiled_tape.rs` checks it
//! on random expressions.

pub use super::codegen::CompileError;
use super::codegen::{Body, define, failed};
use super::tape::{MAX_TERMS, Tape};
use cranelift_codegen::settings::{self, Configurable};
use cranelift_jit::{JITBuilder, JITModule};

/// `(states, inputs, terms, out)`: the field.
type FieldEntry = unsafe extern "C" fn(*const f64, *const f64, *const f64, *mut f64);
/// `(states, inputs, terms, h, out)`: one RK4 step's increment.
type StepEntry = unsafe extern "C" fn(*const f64, *const f64, *const f64, f64, *mut f64);
/// `(states, inputs, terms, h, steps, out)`: the state after `steps` RK4 steps.
type StepsEntry = unsafe extern "C" fn(*const f64, *const f64, *const f64, f64, u64, *mut f64);

/// A tape's state expressions as machine code: the vector field, and one classical RK4
/// step's increment with the field inlined in its four stages (one call per step, the
/// stages' states in registers).
pub struct CompiledTape {
    field: FieldEntry,
    /// `None` for a tape compiled for its values only ([`CompiledTape::field_only`]).
    step: Option<StepEntry>,
    /// Consecutive steps in one call, the state in registers from step to step.
    steps: Option<StepsEntry>,
    outputs: usize,
    states: usize,
    inputs: usize,
    /// Owns the code the entries point into; freed on drop.
    module: Option<JITModule>,
}

// SAFETY: after `finalize_definitions` the module is never touched again until it is
// dropped; the code it holds is read-only and executable, and the functions it compiles
// read only the memory behind their three input pointers and write only `out`, so calling
// them from several threads at once is as safe as calling a pure Rust function.
unsafe impl Send for CompiledTape {}
unsafe impl Sync for CompiledTape {}

impl std::fmt::Debug for CompiledTape {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("CompiledTape")
            .field("outputs", &self.outputs)
            .finish_non_exhaustive()
    }
}

impl Drop for CompiledTape {
    fn drop(&mut self) {
        if let Some(module) = self.module.take() {
            // SAFETY: the entries are the only pointers into the module's code, they live
            // in `self`, and no call through them can be running while `self` is dropped.
            unsafe { module.free_memory() };
        }
    }
}

impl CompiledTape {
    /// Compiles the state tape of `tape`, which reads `states` states and `inputs` inputs.
    /// The RK4 step needs the tape's outputs to be the states' derivatives, one per state.
    pub fn new(tape: &Tape, states: usize, inputs: usize) -> Result<Self, CompileError> {
        Self::compile(tape, states, inputs, true)
    }

    /// The tape's values only, without the RK4 step: for expressions that are not a vector
    /// field (a closed-form flow), whose four inlined stages would only cost compile time.
    pub fn field_only(tape: &Tape, states: usize, inputs: usize) -> Result<Self, CompileError> {
        Self::compile(tape, states, inputs, false)
    }

    fn compile(
        tape: &Tape,
        states: usize,
        inputs: usize,
        with_step: bool,
    ) -> Result<Self, CompileError> {
        let mut flags = settings::builder();
        flags.set("opt_level", "speed").map_err(failed)?;
        // The JIT places code anywhere in memory: calls need absolute addresses.
        flags
            .set("use_colocated_libcalls", "false")
            .map_err(failed)?;
        flags.set("is_pic", "false").map_err(failed)?;
        let isa = cranelift_native::builder()
            .map_err(failed)?
            .finish(settings::Flags::new(flags))
            .map_err(failed)?;
        let mut module = JITModule::new(JITBuilder::with_isa(
            isa,
            cranelift_module::default_libcall_names(),
        ));
        let field = define(&mut module, tape, states, inputs, Body::Field)?;
        let stepping = if with_step {
            Some((
                define(&mut module, tape, states, inputs, Body::Step)?,
                define(&mut module, tape, states, inputs, Body::Steps)?,
            ))
        } else {
            None
        };
        module.finalize_definitions().map_err(failed)?;
        // SAFETY: each pointer is the function just defined with the signature of its
        // entry type (pointer arguments, `h` as an f64, `steps` as a 64-bit integer, no
        // result), in the platform's C calling convention (the module's default).
        let (field, step, steps) = unsafe {
            let field =
                std::mem::transmute::<*const u8, FieldEntry>(module.get_finalized_function(field));
            match stepping {
                Some((step, steps)) => (
                    field,
                    Some(std::mem::transmute::<*const u8, StepEntry>(
                        module.get_finalized_function(step),
                    )),
                    Some(std::mem::transmute::<*const u8, StepsEntry>(
                        module.get_finalized_function(steps),
                    )),
                ),
                None => (field, None, None),
            }
        };
        Ok(Self {
            field,
            step,
            steps,
            outputs: tape.outputs().len(),
            states,
            inputs,
            module: Some(module),
        })
    }

    /// The code reads `x[..states]`, `u[..inputs]`, `terms[..MAX_TERMS]` and writes
    /// `out[..outputs]`: these checks make every call sound, whoever the caller.
    fn check(&self, x: &[f64], u: &[f64], out: &[f64]) {
        assert!(
            x.len() >= self.states && u.len() >= self.inputs && out.len() >= self.outputs,
            "compiled vector field called with {} states, {} inputs and {} outputs",
            x.len(),
            u.len(),
            out.len()
        );
    }

    /// [`CompiledTape::check`] for the RK4 step functions, which also need one derivative
    /// per state.
    fn check_step(&self, x: &[f64], u: &[f64], out: &[f64]) {
        self.check(x, u, out);
        assert_eq!(
            self.outputs, self.states,
            "a step needs one derivative per state"
        );
    }

    /// What [`Tape::eval`] writes to `out`, computed by the machine code.
    #[inline]
    pub fn eval(&self, x: &[f64], u: &[f64], terms: &[f64; MAX_TERMS], out: &mut [f64]) {
        self.check(x, u, out);
        // SAFETY: the lengths are checked; the function touches nothing else.
        unsafe { (self.field)(x.as_ptr(), u.as_ptr(), terms.as_ptr(), out.as_mut_ptr()) }
    }

    /// The increment of one classical RK4 step of length `h` from `x`, written to `out`:
    /// what [`crate::integrate::rk4_increment`] computes with the interpreted field, bit
    /// for bit (the same operations in the same order, none fused).
    #[inline]
    pub fn rk4_increment(
        &self,
        x: &[f64],
        u: &[f64],
        terms: &[f64; MAX_TERMS],
        h: f64,
        out: &mut [f64],
    ) {
        self.check_step(x, u, out);
        let step = self.step.expect("a tape compiled with its RK4 step");
        // SAFETY: the lengths are checked; the function touches nothing else.
        unsafe { step(x.as_ptr(), u.as_ptr(), terms.as_ptr(), h, out.as_mut_ptr()) }
    }

    /// The state after `steps` classical RK4 steps of length `h` from `x`, written to
    /// `out`: each step `x + rk4_increment(x)`, bit for bit, in one call.
    #[inline]
    pub fn rk4_steps(
        &self,
        x: &[f64],
        u: &[f64],
        terms: &[f64; MAX_TERMS],
        h: f64,
        steps: u64,
        out: &mut [f64],
    ) {
        self.check_step(x, u, out);
        let run = self.steps.expect("a tape compiled with its RK4 step");
        // SAFETY: the lengths are checked; the function touches nothing else.
        unsafe {
            run(
                x.as_ptr(),
                u.as_ptr(),
                terms.as_ptr(),
                h,
                steps,
                out.as_mut_ptr(),
            )
        }
    }
}
