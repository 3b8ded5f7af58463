"""The ``gl`` backend's translation: NV_vertex_program IR -> a GLSL 3.30 vertex shader (pure: no
GL here; `vpasm.sim.backends.gl` compiles and runs it with transform feedback on a headless
OpenGL context, moderngl on Mesa llvmpipe).

It exists as an independent cross-check of the NumPy executors: a second, unrelated
implementation of every instruction of §2.14.1.10 (and NV_vertex_program1_1's DPH, RCC, SUB and
ABS), executed by a real GL shader compiler. It is the one place besides
`vpasm.asm.semantics` that says what an instruction does, and that is on purpose: a cross-check
that ran the same definition would check nothing. The translation is driven by one table,
``EMITTERS``, that maps every opcode of ``vpasm.asm.isa.OPCODES`` to the GLSL it becomes.

What GLSL on llvmpipe can follow and what it cannot (measured by tests/test_glsl.py):

* swizzles, negation, write masks, register initial values, relative addressing with the
  out-of-range rule of §2.14.1.9, and the special values of RCP, RSQ, RCC, EXP, LOG and LIT are
  kept exactly (tested on bits, not float comparisons, so the compiler cannot fold them away);
* ``0 * x = +0`` for every x (§2.14.1.11) is emulated when asked for (``zero_times_anything``);
  the spec's SLT/SGE order (-0 < +0, -NaN < -Inf, +Inf < +NaN) likewise (``ordered_compare``);
* registers and helper locals are declared ``precise`` (GL_ARB_gpu_shader5) so that Mesa
  evaluates each instruction as written: without it, it rewrites a*b + a*c into a*(b+c),
  x + -x into 0, sums x+y+z+w pairwise and turns (t < u) ? t : u into fmin. llvmpipe does not
  contract a*b + c into a fused multiply-add either way. Under ``fast`` the results are then
  bit-identical to the simd executor except where llvmpipe's exp2/log2 approximations enter
  (EXP.z, LOG.z, LIT.z);
* not followed: the rounding mode is the CPU's round-to-nearest (the spec asks for round toward
  zero); llvmpipe flushes denormal operands and results of arithmetic to a signed zero, while
  plain copies (MOV) keep a denormal's bits; invalid operations give x86's negative default
  NaN (0xFFC00000), not the spec's +NaN. Results are float32 but not bit-identical to the
  ``spec`` policy.

Public API: ``translate``, ``GLSLProgram``, ``EMITTERS`` (the runtime: `vpasm.sim.backends.gl`).
"""

from __future__ import annotations

from collections.abc import Callable, Iterable
from dataclasses import dataclass, field

from ...asm.analysis import live_masks
from ...asm.errors import VPError
from ...asm.ir import IDENTITY, Instruction, Program, RegFile, SrcReg
from ...asm.isa import COMPONENTS, HPOS, NUM_PARAMS, OPCODES, OUTPUT_NAMES

#: ARL result for a source that is NaN, infinite or beyond +-256: far enough out of 0..95 that no
#: relative offset (-64..63, §2.14.1.7) can bring it back into range.
_ADDRESS_SENTINEL = 1 << 20


# --------------------------------------------------------------------------------------------
# GLSL helpers. Every special value is produced and detected through bit patterns
# (uintBitsToFloat / floatBitsToUint): GLSL does not promise IEEE Inf/NaN, and Mesa's
# optimiser may rewrite float comparisons (e.g. !(a >= b) into a < b) as if NaN did not exist.
# --------------------------------------------------------------------------------------------

_HELPER_COMMON = """\
float vp_inf() { return uintBitsToFloat(0x7F800000u); }
float vp_nan() { return uintBitsToFloat(0x7FC00000u); }
bool vp_isnan(float x) { return (floatBitsToUint(x) & 0x7FFFFFFFu) > 0x7F800000u; }
"""

# §2.14.1.11: "0.0 times anything is +0.0", also for Inf and NaN. A factor whose exponent
# bits are all zero (a zero or a denormal, which the spec flushes to zero and llvmpipe's
# arithmetic treats as zero) zeroes the product through an integer mask on its bits, which no
# float optimisation can see through.
_HELPER_MUL_ZERO = """\
vec4 vp_mul(vec4 a, vec4 b) {
    uvec4 ea = floatBitsToUint(a) & 0x7F800000u;
    uvec4 eb = floatBitsToUint(b) & 0x7F800000u;
    uvec4 keep = uvec4(0u) - uvec4(greaterThan(min(ea, eb), uvec4(0u)));
    VP_PRECISE vec4 p = a * b;
    return uintBitsToFloat(floatBitsToUint(p) & keep);
}
float vp_mul1(float a, float b) { return vp_mul(vec4(a), vec4(b)).x; }
"""

_HELPER_MUL_IEEE = """\
vec4 vp_mul(vec4 a, vec4 b) { VP_PRECISE vec4 p = a * b; return p; }
float vp_mul1(float a, float b) { VP_PRECISE float p = a * b; return p; }
"""

# The dot products sum the products left to right, as the RTL of §2.14.1.10.8/9 and DPH write
# (unless precise, Mesa sums a dot product pairwise, (x + y) + (z + w): measured).
_HELPER_DOT = """\
float vp_dp3(vec4 a, vec4 b) {
    vec4 p = vp_mul(a, b);
    VP_PRECISE float s = p.x + p.y;
    s = s + p.z;
    return s;
}
float vp_dp4(vec4 a, vec4 b) {
    vec4 p = vp_mul(a, b);
    VP_PRECISE float s = p.x + p.y;
    s = s + p.z;
    s = s + p.w;
    return s;
}
float vp_dph(vec4 a, vec4 b) {
    vec4 p = vp_mul(a, b);
    VP_PRECISE float s = p.x + p.y;
    s = s + p.z;
    s = s + b.w;
    return s;
}
"""

# §2.14.1.10.6: RCP(1) is exactly 1; +-0 -> +-Inf and +-Inf -> +-0 (the sign carried over).
_HELPER_RCP = """\
float vp_rcp(float t) {
    if (t == 1.0) return 1.0;
    uint bits = floatBitsToUint(t);
    uint mag = bits & 0x7FFFFFFFu;
    uint sign = bits & 0x80000000u;
    if (mag == 0u) return uintBitsToFloat(sign | 0x7F800000u);
    if (mag == 0x7F800000u) return uintBitsToFloat(sign);
    VP_PRECISE float u = 1.0 / t;
    return u;
}
"""

# NV_vertex_program1_1 §2.14.1.10.19: RCP, then clamp the magnitude into [2^-64, 2^64]
# keeping the sign (Positive() counts +0 as positive and -0 as negative).
_HELPER_RCC = """\
float vp_rcc(float t) {
    float u = vp_rcp(t);
    float hi = uintBitsToFloat(0x5F800000u);
    float lo = uintBitsToFloat(0x1F800000u);
    if ((floatBitsToUint(u) & 0x80000000u) == 0u) {
        return vp_pick1(u > hi, hi, vp_pick1(u < lo, lo, u));
    }
    return vp_pick1(u < -hi, -hi, vp_pick1(u > -lo, -lo, u));
}
"""

# §2.14.1.10.7: 1/sqrt(|t|), with RSQ(+-0) = +Inf and RSQ(+-Inf) = 0.
_HELPER_RSQ = """\
float vp_rsq(float t) {
    uint mag = floatBitsToUint(t) & 0x7FFFFFFFu;
    if (mag == 0u) return vp_inf();
    if (mag == 0x7F800000u) return 0.0;
    VP_PRECISE float root = sqrt(uintBitsToFloat(mag));
    VP_PRECISE float u = 1.0 / root;
    return u;
}
"""

# §2.14.1.10.15: x = 2^floor(t) built from its exponent bits (exact, unlike exp2), y = the
# fraction, z = x * 2^y. 2^floor(t) overflows above 2^127 and underflows below 2^-126 (the
# smallest normal float: denormals are flushed, §2.14.1.11), giving the spec's two special rows.
_HELPER_EXP = """\
vec4 vp_exp(float t) {
    if (vp_isnan(t)) return vec4(vp_nan(), vp_nan(), vp_nan(), 1.0);
    float f = floor(t);
    if (f > 127.0) return vec4(vp_inf(), 0.0, vp_inf(), 1.0);
    if (f < -126.0) return vec4(0.0, 0.0, 0.0, 1.0);
    float x = uintBitsToFloat(uint(int(f) + 127) << 23);
    VP_PRECISE float y = t - f;
    VP_PRECISE float z = x * exp2(y);
    return vec4(x, y, z, 1.0);
}
"""

# §2.14.1.10.16: exponent and mantissa of |t| read from its bits; zero (and a denormal, which
# the spec flushes to zero) gives (-Inf, 1, -Inf, 1), infinity (+Inf, 1, +Inf, 1).
_HELPER_LOG = """\
vec4 vp_log(float t) {
    uint mag = floatBitsToUint(t) & 0x7FFFFFFFu;
    if (mag > 0x7F800000u) return vec4(vp_nan(), vp_nan(), vp_nan(), 1.0);
    if (mag == 0x7F800000u) return vec4(vp_inf(), 1.0, vp_inf(), 1.0);
    if (mag < 0x00800000u) return vec4(-vp_inf(), 1.0, -vp_inf(), 1.0);
    float e = float(int(mag >> 23) - 127);
    float m = uintBitsToFloat((mag & 0x007FFFFFu) | 0x3F800000u);
    VP_PRECISE float z = e + log2(m);
    return vec4(e, m, z, 1.0);
}
"""

# §2.14.1.10.17: the power is clamped to +-(128 - 1/256) (s8.8), x and y at 0; the specular
# term is EXP(w * LOG(y)) with EXP's and LOG's special values, and w = 0 gives 2^0 = 1 for
# every y, 0 included: the spec's own note on LIT, which every policy keeps (even IEEE fast,
# where 0 * -Inf is otherwise NaN).
_HELPER_LIT = """\
vec4 vp_lit(vec4 t) {
    float x = vp_pick1(t.x < 0.0, 0.0, t.x);
    float y = vp_pick1(t.y < 0.0, 0.0, t.y);
    float w = vp_pick1(t.w < -127.99609375, -127.99609375, t.w);
    w = vp_pick1(w > 127.99609375, 127.99609375, w);
    float z = x > 0.0 ? (w == 0.0 ? 1.0 : vp_exp(vp_mul1(w, vp_log(y).z)).z) : 0.0;
    return vec4(1.0, x, z, 1.0);
}
"""

# The spec's SLT/SGE order (§2.14.1.11): the float bits as a sign-magnitude integer turned into
# two's complement give -NaN < -Inf < ... < -0 < +0 < ... < +Inf < +NaN.
_HELPER_ORDER = """\
ivec4 vp_key(vec4 a) { ivec4 b = floatBitsToInt(a); return b ^ ((b >> 31) & 0x7FFFFFFF); }
"""

_HELPER_ARL = f"""\
int vp_arl(float t) {{
    // NaN, Inf and anything beyond +-256 would make int() undefined: send it out of range.
    if ((floatBitsToUint(t) & 0x7FFFFFFFu) > 0x43800000u) return {_ADDRESS_SENTINEL};
    return int(floor(t));
}}
"""


def _helper_rel(size: int) -> str:
    # §2.14.1.9: relative reads outside the parameter file read (0,0,0,0).
    # The out-of-range zero comes from the vp_zero uniform: with A0 known at compile time a
    # literal would let Mesa fold x * 0 to 0 for Inf and NaN x (measured).
    return (f"vec4 vp_rel(int i) {{ return (i >= 0 && i < {size}) ? c[i] : vec4(vp_zero); }}\n")


# A per-component choice made on the bits: mix()/?: on floats lets Mesa turn the RTL's
# (t < u) ? t : u into fmin/fmax, which treat NaN and signed zeros differently (measured).
_HELPER_PICK = """\
vec4 vp_pick(bvec4 c, vec4 a, vec4 b) {
    uvec4 m = uvec4(0u) - uvec4(c);
    return uintBitsToFloat((floatBitsToUint(a) & m) | (floatBitsToUint(b) & ~m));
}
float vp_pick1(bool c, float a, float b) { return vp_pick(bvec4(c), vec4(a), vec4(b)).x; }
"""

#: Helper name -> the helpers it calls, so that only what a program needs is emitted.
_HELPER_DEPS: dict[str, tuple[str, ...]] = {
    "common": (), "pick": (), "mul": (), "dot": ("mul",), "rcp": (), "rcc": ("rcp", "pick"),
    "rsq": ("common",), "exp": ("common",), "log": ("common",),
    "lit": ("mul", "exp", "log", "pick"), "order": (), "arl": (), "rel": (),
}
_HELPER_ORDERING = tuple(_HELPER_DEPS)


# --------------------------------------------------------------------------------------------
# The opcode table: one emitter per opcode.
# --------------------------------------------------------------------------------------------

@dataclass
class _Emit:
    """What an emitter gets: the GLSL of each source (vector and scalar forms) and the
    translation's switches; ``need`` records helpers the emitted code calls."""

    vec: list[str]
    scal: list[str]
    raw: list[str]  # vector form without the negation (ABS ignores the sign, see below)
    ordered_compare: bool
    helpers: set[str] = field(default_factory=set)

    def need(self, *names: str) -> None:
        self.helpers.update(names)

    def mul(self, a: str, b: str) -> str:
        self.need("mul")
        return f"vp_mul({a}, {b})"

    def call(self, helper: str, fn: str, *args: str) -> str:
        self.need(helper)
        return f"{fn}({', '.join(args)})"

    def compare(self, glsl_fn: str) -> str:
        t, u = self.vec[0], self.vec[1]
        if self.ordered_compare:
            self.need("order")
            return f"vec4({glsl_fn}(vp_key({t}), vp_key({u})))"
        return f"vec4({glsl_fn}({t}, {u}))"


#: An emitter returns the instruction's result as GLSL: a ``vec4`` expression, a ``float`` for
#: the replicated-scalar results ("ssss" in the opcode table), an ``int`` for ARL.
Emitter = Callable[[_Emit], str]


def _select(cond_fn: str) -> Emitter:
    # MIN/MAX as the RTL's (t < u) ? t : u and (t >= u) ? t : u, per component, so that
    # signed zeros come out as the RTL says; a NaN operand gives NaN, as vpasm's policies
    # decide (§2.14.1.11: computations involving NaN give NaN; spec/ISA.md).
    def emit(e: _Emit) -> str:
        t, u = e.vec[0], e.vec[1]
        chosen = e.call("pick", "vp_pick", f"{cond_fn}({t}, {u})", t, u)
        either_nan = f"bvec4(uvec4(isnan({t})) | uvec4(isnan({u})))"
        return e.call("pick", "vp_pick", either_nan, "vec4(uintBitsToFloat(0x7FC00000u))",
                      chosen)
    return emit


def _abs(e: _Emit) -> str:
    # NV_vertex_program1_1 §2.14.1.10.21: (t >= 0) ? t : -t, so ABS of a -0 is -0, unlike
    # GLSL's abs(). The operand's sign applies first, as for every source (§2.14.1.9; the
    # decision in spec/ISA.md, shared with the simd and reference executors).
    t = e.vec[0]
    return e.call("pick", "vp_pick", f"greaterThanEqual({t}, vec4(0.0))", t, f"-{t}")


def _dst(e: _Emit) -> str:
    # §2.14.1.10.10: (1, t.y * u.y, t.z, u.w); the product obeys 0 * x = 0 like MUL.
    e.need("mul")
    t, u = e.vec[0], e.vec[1]
    return f"vec4(1.0, vp_mul1(({t}).y, ({u}).y), ({t}).z, ({u}).w)"


EMITTERS: dict[str, Emitter] = {
    "ARL": lambda e: e.call("arl", "vp_arl", e.scal[0]),
    "MOV": lambda e: e.vec[0],
    "MUL": lambda e: e.mul(e.vec[0], e.vec[1]),
    "ADD": lambda e: f"{e.vec[0]} + {e.vec[1]}",
    "MAD": lambda e: f"{e.mul(e.vec[0], e.vec[1])} + {e.vec[2]}",
    "RCP": lambda e: e.call("rcp", "vp_rcp", e.scal[0]),
    "RSQ": lambda e: e.call("rsq", "vp_rsq", e.scal[0]),
    "DP3": lambda e: e.call("dot", "vp_dp3", e.vec[0], e.vec[1]),
    "DP4": lambda e: e.call("dot", "vp_dp4", e.vec[0], e.vec[1]),
    "DST": _dst,
    "MIN": _select("lessThan"),
    "MAX": _select("greaterThanEqual"),
    "SLT": lambda e: e.compare("lessThan"),
    "SGE": lambda e: e.compare("greaterThanEqual"),
    "EXP": lambda e: e.call("exp", "vp_exp", e.scal[0]),
    "LOG": lambda e: e.call("log", "vp_log", e.scal[0]),
    "LIT": lambda e: e.call("lit", "vp_lit", e.vec[0]),
    "DPH": lambda e: e.call("dot", "vp_dph", e.vec[0], e.vec[1]),
    "RCC": lambda e: e.call("rcc", "vp_rcc", e.scal[0]),
    "SUB": lambda e: f"{e.vec[0]} - {e.vec[1]}",
    "ABS": _abs,
}


# --------------------------------------------------------------------------------------------
# Translation
# --------------------------------------------------------------------------------------------

@dataclass(frozen=True)
class GLSLProgram:
    """A translated program.

    ``varyings`` are the transform-feedback outputs in capture order, ``outputs`` the output
    register index each one carries; ``attributes`` the attribute locations the shader declares
    (``v_i`` at location i); ``constants`` the declared length of ``c[]`` (0: none);
    ``line_map`` maps a GLSL line number (1-based) to the .vp line it was emitted for.
    ``uses_mvp``: HPOS of a position-invariant program, computed from the ``vp_mvp`` uniform.
    """

    source: str
    varyings: tuple[str, ...]
    outputs: tuple[int, ...]
    attributes: tuple[int, ...]
    constants: int
    line_map: dict[int, int] = field(hash=False)
    filename: str = "<program>"
    uses_mvp: bool = False


def _component_text(indices: Iterable[int]) -> str:
    return "".join(COMPONENTS[i] for i in indices)


class _Translator:
    def __init__(self, program: Program, outputs: tuple[int, ...], zero_times_anything: bool,
                 ordered_compare: bool, max_constants: int, precise: bool) -> None:
        self.program = program
        self.precise = precise
        self.outputs = outputs
        self.zero = zero_times_anything
        self.ordered = ordered_compare
        self.max_constants = max_constants
        self.temps: set[int] = set()
        self.attributes: set[int] = set()
        self.max_param = -1
        self.relative = False
        self.uses_address = False
        self.helpers: set[str] = set()

    def register(self, src: SrcReg) -> str:
        if src.file is RegFile.TEMP:
            self.temps.add(src.index)
            return f"R{src.index}"
        if src.file is RegFile.ATTRIB:
            self.attributes.add(src.index)
            return f"v_{src.index}"
        if src.file is RegFile.PARAM:
            if src.relative:
                self.relative = True
                self.uses_address = True
                self.helpers.add("rel")
                if src.index == 0:
                    return "vp_rel(A0)"
                return f"vp_rel(A0 {'+' if src.index > 0 else '-'} {abs(src.index)})"
            if not 0 <= src.index < self.max_constants:
                raise VPError(f"{self.program.filename}:{src.span.line}: c[{src.index}] is "
                              f"beyond the {self.max_constants} program parameters")
            self.max_param = max(self.max_param, src.index)
            return f"c[{src.index}]"
        raise VPError(f"{self.program.filename}:{src.span.line}: cannot read register "
                      f"{src.register_text()}")

    def sources(self, ins: Instruction) -> _Emit:
        vec, scal, raw = [], [], []
        for src in ins.srcs:
            reg = self.register(src)
            sw = "" if src.swizzle == IDENTITY else "." + _component_text(src.swizzle)
            one = f"{reg}.{COMPONENTS[src.swizzle[0]]}"
            raw.append(f"{reg}{sw}")
            vec.append(f"(-{reg}{sw})" if src.negate else f"{reg}{sw}")
            scal.append(f"(-{one})" if src.negate else one)
        return _Emit(vec, scal, raw, self.ordered)

    def destination(self, ins: Instruction, mask: str) -> str:
        dst = ins.dst
        if dst.file is RegFile.TEMP:
            self.temps.add(dst.index)
            name = f"R{dst.index}"
        elif dst.file is RegFile.OUTPUT:
            name = f"o_{OUTPUT_NAMES[dst.index]}"
        else:
            raise VPError(f"{self.program.filename}:{ins.span.line}: the gl backend cannot "
                          f"write {dst.register_text()}")
        return name if mask == "xyzw" else f"{name}.{mask}"

    def statement(self, ins: Instruction, mask: str) -> str:
        emitter = EMITTERS.get(ins.opcode)
        if emitter is None:
            raise VPError(f"{self.program.filename}:{ins.span.line}: no GLSL translation for "
                          f"{ins.opcode}")
        ctx = self.sources(ins)
        expr = emitter(ctx)
        self.helpers |= ctx.helpers
        if ins.dst.file is RegFile.ADDRESS:
            self.uses_address = True
            return f"A0 = {expr};"
        target = self.destination(ins, mask)
        # Write masks (§2.14.1.9): only the masked (and live) components are assigned.
        if ins.info.output == "ssss":  # one scalar replicated into every written component
            width = "" if len(mask) == 1 else f"vec{len(mask)}"
            return f"{target} = {width}({expr});"
        if mask == "xyzw":
            return f"{target} = {expr};"
        return f"{target} = ({expr}).{mask};"

    def helper_text(self) -> str:
        wanted: set[str] = set()
        stack = list(self.helpers)
        while stack:
            h = stack.pop()
            if h not in wanted:
                wanted.add(h)
                stack.extend(_HELPER_DEPS[h])
        texts = {
            "common": _HELPER_COMMON, "pick": _HELPER_PICK,
            "mul": _HELPER_MUL_ZERO if self.zero else _HELPER_MUL_IEEE,
            "dot": _HELPER_DOT, "rcp": _HELPER_RCP, "rcc": _HELPER_RCC, "rsq": _HELPER_RSQ,
            "exp": _HELPER_EXP, "log": _HELPER_LOG, "lit": _HELPER_LIT,
            "order": _HELPER_ORDER, "arl": _HELPER_ARL,
            "rel": _helper_rel(self.max_constants),
        }
        return "".join(texts[h] for h in _HELPER_ORDERING if h in wanted)

    def run(self) -> GLSLProgram:
        program = self.program
        masks = live_masks(program, self.outputs)
        body: list[tuple[str, int]] = []
        for ins, mask in zip(program.instructions, masks, strict=True):
            if mask:  # dead instructions (nothing wanted depends on them) are left out
                body.append((self.statement(ins, mask), ins.span.line))
        uses_mvp = program.position_invariant and HPOS in self.outputs
        if uses_mvp:
            self.attributes.add(0)

        lines: list[str] = ["#version 330 core"]
        # 'precise' (ARB_gpu_shader5) forbids the optimiser's value-changing rewrites, which
        # Mesa otherwise applies (measured: a*b + a*c becomes a*(b+c), x + -x becomes 0), so
        # each instruction is evaluated as its RTL is written.
        qualifier = "precise " if self.precise else ""
        if self.precise:
            lines.append("#extension GL_ARB_gpu_shader5 : require")
        # 'precise' does not reach into the helpers' bodies from their callers (measured):
        # their locals carry it themselves.
        lines.append(f"#define VP_PRECISE {qualifier.strip()}".rstrip())
        lines.append(f"// {program.filename} ({program.version.value}) translated by vpasm; "
                     "one .vp instruction per line marked vp:LINE.")
        lines += [f"layout(location = {i}) in vec4 v_{i};" for i in sorted(self.attributes)]
        constants = 0
        if self.relative:
            constants = self.max_constants
        elif self.max_param >= 0:
            constants = self.max_param + 1
        if constants:
            lines.append(f"uniform vec4 c[{constants}];")
        if uses_mvp:
            lines.append("uniform mat4 vp_mvp;  // NV_position_invariant: HPOS as GL computes it")
        if self.temps or self.relative:
            # Temporaries start at 0 (§2.14.1.4), but a literal 0 lets Mesa fold x * 0 to 0
            # and x + 0 to x, which IEEE does not allow for Inf and NaN (measured): the zero
            # comes from a uniform the compiler cannot see through.
            lines.append("uniform float vp_zero;")
        varyings = tuple(f"o_{OUTPUT_NAMES[o]}" for o in self.outputs)
        lines += [f"{qualifier}out vec4 {name};" for name in varyings]
        lines += self.helper_text().splitlines()
        lines.append("void main() {")
        # Initial values (§2.14.1.3-2.14.1.5): temporaries 0, results (0,0,0,1), A0 0.
        lines += [f"    {qualifier}vec4 R{i} = vec4(vp_zero);" for i in sorted(self.temps)]
        if self.uses_address:
            lines.append("    int A0 = 0;")
        lines += [f"    {name} = vec4(0.0, 0.0, 0.0, 1.0);" for name in varyings]
        line_map: dict[int, int] = {}
        for text, vp_line in body:
            lines.append(f"    {text}  // vp:{vp_line}")
            line_map[len(lines)] = vp_line
        if uses_mvp:
            lines.append("    o_HPOS = vp_mvp * v_0;")
        lines.append("}")
        return GLSLProgram("\n".join(lines) + "\n", varyings, self.outputs,
                           tuple(sorted(self.attributes)), constants, line_map,
                           program.filename, uses_mvp)


def translate(program: Program, outputs: Iterable[int] | None = None, *,
              zero_times_anything: bool = True, ordered_compare: bool = True,
              max_constants: int = NUM_PARAMS, precise: bool = True) -> GLSLProgram:
    """Translate ``program`` into a GLSL 3.30 vertex shader computing ``outputs`` (output
    register indices, in capture order; None = every output the program writes, plus HPOS for
    a position-invariant program).

    ``zero_times_anything`` emulates §2.14.1.11's ``0 * x = +0`` in MUL, MAD, DP3, DP4, DPH,
    DST and LIT (off: IEEE products, 0 * Inf = NaN). ``ordered_compare`` makes SLT/SGE use the
    spec's order with -0 < +0 and signed NaNs beyond the infinities (off: IEEE comparisons).
    ``max_constants`` is the size of the program parameter file: the ``c[]`` declared under
    relative addressing and the range outside which relative reads give (0,0,0,0).
    ``precise`` declares registers ``precise`` (GL_ARB_gpu_shader5) so that the GLSL compiler
    keeps the operations as written (no reassociation, factoring or contraction).
    """
    if program.is_state_program:
        raise VPError(f"{program.filename}: vertex state programs (!!VSP1.0) write program "
                      "parameters, which transform feedback cannot return; the gl backend "
                      "runs only vertex programs (run state programs with the reference or "
                      "simd backend)")
    if outputs is None:
        written = {i.dst.index for i in program.instructions if i.dst.file is RegFile.OUTPUT}
        if program.position_invariant:
            written.add(HPOS)
        wanted = tuple(sorted(written))
    else:
        wanted = tuple(dict.fromkeys(outputs))
    for o in wanted:
        if not 0 <= o < len(OUTPUT_NAMES):
            raise VPError(f"no output register {o}")
    missing = set(OPCODES) - set(EMITTERS)
    if missing:  # the table must cover the ISA; a test checks this too
        raise VPError(f"gl backend has no translation for {', '.join(sorted(missing))}")
    return _Translator(program, wanted, zero_times_anything, ordered_compare,
                       max_constants, precise).run()
