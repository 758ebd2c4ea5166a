"""The C code of a filter's chunk loop: a plain C ``for`` loop around the CasADi-generated step.

``kalman.chunk_loop`` describes the loop as CasADi's ``mapaccum`` of the step; the VM evaluates
that Function. Its generated C, though, is a tower of nested unrolled loops that copies every
constant input (Q, R, bounds, floor, θ) once per sample (``repmat``), keeps every sample's
covariance and copies each output up through the levels: about 3 MB of work memory per chunk
of 1024 samples, which evicts the step's code from the L2 cache. ``write_chunk_loop`` writes
instead the step (CasADi's code generator, outputs densified) and a loop that passes the
constant inputs by pointer and ping-pongs P between two buffers, with the external-function
API of the same signature, so ``casadi.external`` loads it like any generated library. The
results are those of ``mapaccum``, bit for bit (same step code, same order of operations;
``tests/backend/test_compiled_driver.py``), except that the loop stops at the record's first
padding sample, where the ``mapaccum`` holds x and P.
"""

from __future__ import annotations

from pathlib import Path

import casadi as ca

_N_IN, _N_OUT = 9, 3

_TEMPLATE = r"""
/* ---- the chunk loop (estune.estimators.loop_c): a C loop around the step above ---- */
static const casadi_int {name}_sp_in[{n_in}][3] = {{{sp_in}}};
static const casadi_int {name}_sp_out[{n_out}][3] = {{{sp_out}}};
static const char* {name}_names_in[{n_in}] = {{{names_in}}};
static const char* {name}_names_out[{n_out}] = {{{names_out}}};

/* (x0, P0, D[nd x N], Q, R, lb, ub, floor, theta) -> (X[nx x N], P_end, Y[ny x N]):
   x_(k+1), P_(k+1), y_k = step(x_k, P_k, D[:, k], Q, ...); X[:, k] = x_(k+1); stops at the
   first padding column (predict flag D[nd-1, k] < 0), leaving its X, Y columns unwritten. */
CASADI_SYMBOL_EXPORT int {name}(const casadi_real** arg, casadi_real** res, casadi_int* iw,
                                casadi_real* w, int mem) {{
  const casadi_real** sarg = arg + {n_in};
  casadi_real** sres = res + {n_out};
  /* w: zeros (absent inputs), P ping-pong, scratch x and y (absent outputs), the step's w */
  casadi_real *zeros = w, *P[2], *xs[2], *ys, *sw;
  const casadi_real *in[{n_in}], *xprev;
  casadi_int i, k;
  P[0] = zeros + {nzero}; P[1] = P[0] + {nxx};
  xs[0] = P[1] + {nxx}; xs[1] = xs[0] + {nx}; ys = xs[1] + {nx}; sw = ys + {ny};
  for (i = 0; i < {nzero}; ++i) zeros[i] = 0;
  for (i = 0; i < {n_in}; ++i) in[i] = arg[i] ? arg[i] : zeros;
  for (i = 0; i < {nxx}; ++i) P[0][i] = in[1][i];
  for (i = 3; i < {n_in}; ++i) sarg[i] = in[i];
  xprev = in[0];
  for (k = 0; k < {n}; ++k) {{
    if (arg[2] && arg[2][k * {nd} + {nd} - 1] < 0) break;
    sarg[0] = xprev;
    sarg[1] = P[k % 2];
    sarg[2] = arg[2] ? arg[2] + k * {nd} : zeros;
    sres[0] = res[0] ? res[0] + k * {nx} : xs[k % 2];
    sres[1] = P[(k + 1) % 2];
    sres[2] = res[2] ? res[2] + k * {ny} : ys;
    if ({step}(sarg, sres, iw, sw, 0)) return 1;
    xprev = sres[0];
  }}
  if (res[1]) for (i = 0; i < {nxx}; ++i) res[1][i] = P[k % 2][i];
  return 0;
}}

CASADI_SYMBOL_EXPORT int {name}_checkout(void) {{ return 0; }}
CASADI_SYMBOL_EXPORT void {name}_release(int mem) {{ (void) mem; }}
CASADI_SYMBOL_EXPORT void {name}_incref(void) {{ }}
CASADI_SYMBOL_EXPORT void {name}_decref(void) {{ }}
CASADI_SYMBOL_EXPORT casadi_int {name}_n_in(void) {{ return {n_in}; }}
CASADI_SYMBOL_EXPORT casadi_int {name}_n_out(void) {{ return {n_out}; }}
CASADI_SYMBOL_EXPORT casadi_real {name}_default_in(casadi_int i) {{ (void) i; return 0; }}
CASADI_SYMBOL_EXPORT const char* {name}_name_in(casadi_int i) {{
  return i >= 0 && i < {n_in} ? {name}_names_in[i] : 0;
}}
CASADI_SYMBOL_EXPORT const char* {name}_name_out(casadi_int i) {{
  return i >= 0 && i < {n_out} ? {name}_names_out[i] : 0;
}}
CASADI_SYMBOL_EXPORT const casadi_int* {name}_sparsity_in(casadi_int i) {{
  return i >= 0 && i < {n_in} ? {name}_sp_in[i] : 0;
}}
CASADI_SYMBOL_EXPORT const casadi_int* {name}_sparsity_out(casadi_int i) {{
  return i >= 0 && i < {n_out} ? {name}_sp_out[i] : 0;
}}
CASADI_SYMBOL_EXPORT int {name}_work(casadi_int* sz_arg, casadi_int* sz_res, casadi_int* sz_iw,
                                     casadi_int* sz_w) {{
  casadi_int a = 0, r = 0, iw = 0, w = 0;
  {step}_work(&a, &r, &iw, &w);
  if (sz_arg) *sz_arg = {n_in} + a;
  if (sz_res) *sz_res = {n_out} + r;
  if (sz_iw) *sz_iw = iw;
  if (sz_w) *sz_w = {nzero} + 2 * {nxx} + 2 * {nx} + {ny} + w;
  return 0;
}}
"""


def _dense(sizes: tuple[int, int]) -> str:
    """CasADi's compact sparsity of a dense matrix: (rows, columns, 1)."""
    return f"{{{sizes[0]}, {sizes[1]}, 1}}"


def write_chunk_loop(fn: ca.Function, folder: Path) -> Path:
    """C source of the chunk loop ``fn`` (``kalman.chunk_loop``: a ``mapaccum`` of a Function
    called "step") written into ``folder``, exporting ``fn.name()``; returns the file."""
    step = fn.find_function("step", -1)
    if fn.n_in() != _N_IN or fn.n_out() != _N_OUT or step.n_in() != _N_IN:
        raise ValueError(f"write_chunk_loop: {fn.name()} is not a filter chunk loop")
    name = fn.name()
    nx, nd, ny, n = step.size1_in(0), step.size1_in(2), step.size1_out(2), fn.size2_in(2)
    args = step.sx_in()
    # dense outputs: the loop indexes them as full columns
    outs = [ca.densify(e) for e in step.call(args)]
    sname = f"{name}_step"
    gen = ca.CodeGenerator(f"{name}.c", {"with_header": False})
    gen.add(ca.Function(sname, args, outs, step.name_in(), step.name_out(), {"cse": True}))
    gen.generate(str(folder) + "/")
    src = folder / f"{name}.c"
    quoted = [f'"{fn.name_in(i)}"' for i in range(_N_IN)]
    text = _TEMPLATE.format(
        name=name, step=sname, n_in=_N_IN, n_out=_N_OUT, nx=nx, nxx=nx * nx, nd=nd, ny=ny, n=n,
        nzero=max(nx * nx, nd, step.nnz_in(3), step.nnz_in(4), step.nnz_in(8)),
        sp_in=", ".join(_dense(fn.size_in(i)) for i in range(_N_IN)),
        sp_out=", ".join(_dense(fn.size_out(i)) for i in range(_N_OUT)),
        names_in=", ".join(quoted),
        names_out=", ".join(f'"{fn.name_out(i)}"' for i in range(_N_OUT)))
    with src.open("a") as f:
        f.write(text)
    return src
