//! The code generator of [`super::compiled`]: a tape's operations as Cranelift
//! instructions, one function per body (the field, one RK4 step, consecutive steps), and the
//! host functions the instructions call.

use super::expr::{Func, sign};
use super::tape::{MAX_TERMS, Op, Tape};
use cranelift_codegen::ir::condcodes::{FloatCC, IntCC};
use cranelift_codegen::ir::{
    AbiParam, BlockArg, InstBuilder, MemFlagsData, Signature, Type, Value, types,
};
use cranelift_frontend::{FunctionBuilder, FunctionBuilderContext};
use cranelift_jit::JITModule;
use cranelift_module::{Linkage, Module};
use std::collections::{HashMap, HashSet};

/// Why a tape could not be compiled (the caller falls back to the interpreter).
#[derive(Debug, thiserror::Error)]
#[error("the vector field could not be compiled to machine code: {0}")]
pub struct CompileError(String);

pub(super) fn failed(e: impl std::fmt::Display) -> CompileError {
    CompileError(e.to_string())
}

/// What a compiled function computes.
#[derive(Clone, Copy, PartialEq)]
pub(super) enum Body {
    Field,
    Step,
    Steps,
}

/// Declares and defines one function of `tape` in `module`.
pub(super) fn define(
    module: &mut JITModule,
    tape: &Tape,
    states: usize,
    inputs: usize,
    body: Body,
) -> Result<cranelift_module::FuncId, CompileError> {
    let config = module.target_config();
    let pointer = config.pointer_type();
    let mut ctx = module.make_context();
    let params = &mut ctx.func.signature.params;
    params.extend([AbiParam::new(pointer); 3]);
    if body != Body::Field {
        params.push(AbiParam::new(types::F64));
    }
    if body == Body::Steps {
        params.push(AbiParam::new(types::I64));
    }
    params.push(AbiParam::new(pointer));
    let mut builder_context = FunctionBuilderContext::new();
    let mut b = FunctionBuilder::new(&mut ctx.func, &mut builder_context);
    let block = b.create_block();
    b.append_block_params_for_function_params(block);
    b.switch_to_block(block);
    b.seal_block(block);
    let args = b.block_params(block).to_vec();
    let out = args[args.len() - 1];
    let mut e = Emitter {
        b,
        pointer,
        inputs: Vec::new(),
        terms: Vec::new(),
    };
    // Only what the tape reads is loaded (the optimizer keeps a load nobody uses), and
    // once, whatever the number of stages that use it. The step's stages read every state.
    let reads = Reads::of(tape);
    let load_if = |e: &mut Emitter<'_>, used: bool, base: Value, k: usize| {
        if used {
            e.load(base, k)
        } else {
            e.b.ins().f64const(0.0)
        }
    };
    e.inputs = (0..inputs)
        .map(|j| load_if(&mut e, reads.input(j), args[1], j))
        .collect();
    e.terms = (0..MAX_TERMS)
        .map(|t| load_if(&mut e, reads.term(t), args[2], t))
        .collect();
    let x: Vec<Value> = (0..states)
        .map(|i| load_if(&mut e, body != Body::Field || reads.state(i), args[0], i))
        .collect();
    let result = match body {
        Body::Field => e.tape(tape, &x),
        Body::Step => e.rk4_increment(tape, &x, args[3]),
        Body::Steps => e.rk4_steps(tape, &x, args[3], args[4]),
    };
    for (k, v) in result.into_iter().enumerate() {
        e.b.ins().store(MemFlagsData::trusted(), v, out, offset(k));
    }
    e.b.ins().return_(&[]);
    e.b.finalize(config);
    let name = match body {
        Body::Field => "vector_field",
        Body::Step => "rk4_increment",
        Body::Steps => "rk4_steps",
    };
    let id = module
        .declare_function(name, Linkage::Local, &ctx.func.signature)
        .map_err(failed)?;
    module.define_function(id, &mut ctx).map_err(failed)?;
    module.clear_context(&mut ctx);
    Ok(id)
}

/// Which states, inputs and terms a tape reads.
struct Reads {
    states: Vec<bool>,
    inputs: Vec<bool>,
    terms: Vec<bool>,
}

impl Reads {
    fn of(tape: &Tape) -> Self {
        let mut r = Reads {
            states: Vec::new(),
            inputs: Vec::new(),
            terms: Vec::new(),
        };
        let mark = |v: &mut Vec<bool>, k: u16| {
            let k = usize::from(k);
            if v.len() <= k {
                v.resize(k + 1, false);
            }
            v[k] = true;
        };
        for &op in tape.ops() {
            match op {
                Op::State(i) => mark(&mut r.states, i),
                Op::Input(j) => mark(&mut r.inputs, j),
                Op::Term(t) => mark(&mut r.terms, t),
                _ => {}
            }
        }
        r
    }

    fn state(&self, i: usize) -> bool {
        self.states.get(i).copied().unwrap_or(false)
    }

    fn input(&self, j: usize) -> bool {
        self.inputs.get(j).copied().unwrap_or(false)
    }

    fn term(&self, t: usize) -> bool {
        self.terms.get(t).copied().unwrap_or(false)
    }
}

fn offset(k: usize) -> i32 {
    // Tapes index states, inputs and terms by u16 and outputs by the tape's length, far below
    // i32::MAX / 8.
    i32::try_from(8 * k).unwrap_or(i32::MAX)
}

struct Emitter<'a> {
    b: FunctionBuilder<'a>,
    pointer: Type,
    inputs: Vec<Value>,
    terms: Vec<Value>,
}

impl Emitter<'_> {
    fn load(&mut self, base: Value, k: usize) -> Value {
        self.b
            .ins()
            .load(types::F64, MemFlagsData::trusted(), base, offset(k))
    }

    /// The tape's outputs at the states `x`.
    ///
    /// A sine and a cosine of the same slot are one call that computes both
    /// ([`sin_cos`]): they share the argument's reduction, which is most of their cost.
    fn tape(&mut self, tape: &Tape, x: &[Value]) -> Vec<Value> {
        let paired = sin_cos_pairs(tape);
        let mut fused: HashMap<u32, (Value, Value)> = HashMap::new();
        let mut slots: Vec<Value> = Vec::with_capacity(tape.ops().len());
        for &op in tape.ops() {
            let v = match op {
                Op::Call(f @ (Func::Sin | Func::Cos), p) if paired.contains(&p) => {
                    let (sin, cos) = *fused.entry(p).or_insert_with(|| {
                        let sc = sin_cos as extern "C" fn(f64) -> SinCos;
                        self.call_pair(sc as usize, slots[p as usize])
                    });
                    if f == Func::Sin { sin } else { cos }
                }
                _ => self.op(op, x, &slots),
            };
            slots.push(v);
        }
        tape.outputs().iter().map(|&s| slots[s as usize]).collect()
    }

    /// `rk4_increment`'s operations, in its order: `a + s * b` for the stages' states, and
    /// `h / 6 * (k1 + 2 k2 + 2 k3 + k4)` summed left to right.
    fn rk4_increment(&mut self, tape: &Tape, x: &[Value], h: Value) -> Vec<Value> {
        let half = self.b.ins().f64const(0.5);
        let half_h = self.b.ins().fmul(half, h);
        let axpy = |e: &mut Self, s: Value, k: &[Value]| -> Vec<Value> {
            x.iter()
                .zip(k)
                .map(|(&a, &b)| {
                    let sb = e.b.ins().fmul(s, b);
                    e.b.ins().fadd(a, sb)
                })
                .collect()
        };
        let k1 = self.tape(tape, x);
        let x2 = axpy(self, half_h, &k1);
        let k2 = self.tape(tape, &x2);
        let x3 = axpy(self, half_h, &k2);
        let k3 = self.tape(tape, &x3);
        let x4 = axpy(self, h, &k3);
        let k4 = self.tape(tape, &x4);
        let (two, six) = (self.b.ins().f64const(2.0), self.b.ins().f64const(6.0));
        let sixth = self.b.ins().fdiv(h, six);
        (0..x.len())
            .map(|i| {
                let t2 = self.b.ins().fmul(two, k2[i]);
                let t3 = self.b.ins().fmul(two, k3[i]);
                let s = self.b.ins().fadd(k1[i], t2);
                let s = self.b.ins().fadd(s, t3);
                let s = self.b.ins().fadd(s, k4[i]);
                self.b.ins().fmul(sixth, s)
            })
            .collect()
    }

    /// The state after `steps` RK4 steps of length `h` from `x`: a loop whose block
    /// carries the step count and the state, each step `x + rk4_increment(x)`.
    fn rk4_steps(&mut self, tape: &Tape, x: &[Value], h: Value, steps: Value) -> Vec<Value> {
        let (body, done) = (self.b.create_block(), self.b.create_block());
        let count = self.b.append_block_param(body, types::I64);
        let state: Vec<Value> = x
            .iter()
            .map(|_| self.b.append_block_param(body, types::F64))
            .collect();
        let end: Vec<Value> = x
            .iter()
            .map(|_| self.b.append_block_param(done, types::F64))
            .collect();
        let args = |count: Value, x: &[Value]| -> Vec<BlockArg> {
            std::iter::once(count)
                .chain(x.iter().copied())
                .map(BlockArg::Value)
                .collect()
        };
        let zero = self.b.ins().iconst(types::I64, 0);
        let start = args(zero, x);
        let skip: Vec<BlockArg> = x.iter().copied().map(BlockArg::Value).collect();
        self.b.ins().brif(steps, body, &start, done, &skip);
        self.b.switch_to_block(body);
        let increment = self.rk4_increment(tape, &state, h);
        let next: Vec<Value> = state
            .iter()
            .zip(&increment)
            .map(|(&a, &d)| self.b.ins().fadd(a, d))
            .collect();
        let count = self.b.ins().iadd_imm_u(count, 1);
        let more = self.b.ins().icmp(IntCC::UnsignedLessThan, count, steps);
        let again = args(count, &next);
        let finished: Vec<BlockArg> = next.iter().copied().map(BlockArg::Value).collect();
        self.b.ins().brif(more, body, &again, done, &finished);
        self.b.seal_block(body);
        self.b.switch_to_block(done);
        self.b.seal_block(done);
        end
    }

    /// A call of the host function at `address` with the signature `params -> f64`.
    fn call(&mut self, address: usize, params: &[Type], args: &[Value]) -> Value {
        let mut sig = Signature::new(self.b.func.signature.call_conv);
        sig.params.extend(params.iter().map(|&t| AbiParam::new(t)));
        sig.returns.push(AbiParam::new(types::F64));
        let sig = self.b.import_signature(sig);
        let callee = self.b.ins().iconst(self.pointer, address as i64);
        let call = self.b.ins().call_indirect(sig, callee, args);
        self.b.inst_results(call)[0]
    }

    /// A call of [`sin_cos`] at `address`: its two results, in `xmm0` and `xmm1` as the C
    /// calling convention returns a struct of two doubles.
    fn call_pair(&mut self, address: usize, a: Value) -> (Value, Value) {
        let mut sig = Signature::new(self.b.func.signature.call_conv);
        sig.params.push(AbiParam::new(types::F64));
        sig.returns
            .extend([AbiParam::new(types::F64), AbiParam::new(types::F64)]);
        let sig = self.b.import_signature(sig);
        let callee = self.b.ins().iconst(self.pointer, address as i64);
        let call = self.b.ins().call_indirect(sig, callee, &[a]);
        let results = self.b.inst_results(call);
        (results[0], results[1])
    }

    fn unary(&mut self, f: extern "C" fn(f64) -> f64, a: Value) -> Value {
        self.call(f as usize, &[types::F64], &[a])
    }

    fn binary(&mut self, f: extern "C" fn(f64, f64) -> f64, a: Value, c: Value) -> Value {
        self.call(f as usize, &[types::F64, types::F64], &[a, c])
    }

    fn op(&mut self, op: Op, x: &[Value], slots: &[Value]) -> Value {
        let at = |i: u32| slots[i as usize];
        match op {
            Op::Const(v) => self.b.ins().f64const(v),
            Op::State(i) => x[usize::from(i)],
            Op::Input(j) => self.inputs[usize::from(j)],
            Op::Term(t) => self.terms[usize::from(t)],
            Op::Neg(p) => self.b.ins().fneg(at(p)),
            Op::Add(p, q) => self.b.ins().fadd(at(p), at(q)),
            Op::Sub(p, q) => self.b.ins().fsub(at(p), at(q)),
            Op::Mul(p, q) => self.b.ins().fmul(at(p), at(q)),
            Op::Div(p, q) => self.b.ins().fdiv(at(p), at(q)),
            Op::PowI(p, n) => {
                let n = self.b.ins().iconst(types::I32, i64::from(n));
                let f = powi as extern "C" fn(f64, i32) -> f64;
                self.call(f as usize, &[types::F64, types::I32], &[at(p), n])
            }
            Op::PowF(p, e) => {
                let e = self.b.ins().f64const(e);
                self.binary(powf, at(p), e)
            }
            Op::Call(Func::Sqrt, p) => self.b.ins().sqrt(at(p)),
            Op::Call(Func::Abs, p) => self.b.ins().fabs(at(p)),
            Op::Call(f, p) => self.unary(host_function(f), at(p)),
            Op::Min(p, q) => self.binary(min, at(p), at(q)),
            Op::Max(p, q) => self.binary(max, at(p), at(q)),
            Op::Sign(p) => self.unary(sign_of, at(p)),
            Op::Choose(p, q, if_less, otherwise) => {
                let less = self.b.ins().fcmp(FloatCC::LessThan, at(p), at(q));
                self.b.ins().select(less, at(if_less), at(otherwise))
            }
        }
    }
}

/// The Rust function the interpreter applies for `f` (`Func::apply`), callable from the
/// compiled code.
fn host_function(f: Func) -> extern "C" fn(f64) -> f64 {
    macro_rules! host {
        ($name:ident) => {{
            extern "C" fn call(x: f64) -> f64 {
                Func::$name.apply(x)
            }
            call
        }};
    }
    match f {
        Func::Sin => host!(Sin),
        Func::Cos => host!(Cos),
        Func::Tan => host!(Tan),
        Func::Asin => host!(Asin),
        Func::Acos => host!(Acos),
        Func::Atan => host!(Atan),
        Func::Exp => host!(Exp),
        Func::Log => host!(Log),
        Func::Sqrt => host!(Sqrt),
        Func::Abs => host!(Abs),
        Func::Sinh => host!(Sinh),
        Func::Cosh => host!(Cosh),
        Func::Tanh => host!(Tanh),
        Func::Sinc => host!(Sinc),
        Func::Dsinc => host!(Dsinc),
    }
}

/// The slots of which a tape takes both the sine and the cosine.
fn sin_cos_pairs(tape: &Tape) -> HashSet<u32> {
    let (mut sines, mut cosines) = (HashSet::new(), HashSet::new());
    for &op in tape.ops() {
        match op {
            Op::Call(Func::Sin, p) => {
                sines.insert(p);
            }
            Op::Call(Func::Cos, p) => {
                cosines.insert(p);
            }
            _ => {}
        }
    }
    sines.intersection(&cosines).copied().collect()
}

/// Two doubles as the C calling convention returns them, in two registers.
#[repr(C)]
struct SinCos {
    sin: f64,
    cos: f64,
}

/// `(x.sin(), x.cos())` in one call ([`crate::special::sin_cos`]).
extern "C" fn sin_cos(x: f64) -> SinCos {
    let (sin, cos) = crate::special::sin_cos(x);
    SinCos { sin, cos }
}

extern "C" fn powi(a: f64, n: i32) -> f64 {
    a.powi(n)
}

extern "C" fn powf(a: f64, e: f64) -> f64 {
    a.powf(e)
}

extern "C" fn min(a: f64, b: f64) -> f64 {
    a.min(b)
}

extern "C" fn max(a: f64, b: f64) -> f64 {
    a.max(b)
}

extern "C" fn sign_of(a: f64) -> f64 {
    sign(a)
}
