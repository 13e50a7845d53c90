"""One place for the numba options of the simulator's kernels (``JIT_FLAGS``) and the
decorator that applies them.

:func:`jit` caches compiled kernels on disk when it can; where numba finds no writable cache
directory (read-only install, no writable HOME, an unwritable ``NUMBA_CACHE_DIR``) it raises
"cannot cache function" when the function is decorated. Then the kernel is compiled without
a cache instead: slower to start, same results. ``NUMBA_DISABLE_JIT=1`` runs everything as
plain Python (the coverage run).

Two ways to inline a shared step into a kernel: :func:`inline_copy` (numba's IR-level
inlining, for any caller) and :func:`splice_calls` (the step's source pasted into the
caller's before numba sees it: the kernel compiled is the one with the step written in,
for the single-turbine loop whose speed is measured against its hand-written form).
"""

from __future__ import annotations

import ast
import builtins
import copy
import inspect
import textwrap
import warnings

from numba import njit

__all__ = ["JIT_FLAGS", "jit", "inline_copy", "splice_calls", "SpliceError",
           "CACHE_FALLBACKS"]

JIT_FLAGS = {"cache": True, "nogil": True, "error_model": "numpy"}

CACHE_FALLBACKS: list[str] = []
"""Qualified names of the kernels compiled without a disk cache in this process."""


def jit(signature=None):
    """``numba.njit`` with :data:`JIT_FLAGS` (eager when ``signature`` is given), falling
    back to ``cache=False`` when numba cannot cache."""
    def decorate(fn):
        args = () if signature is None else (signature,)
        try:
            return njit(*args, **JIT_FLAGS)(fn)
        except RuntimeError as exc:
            if "cannot cache" not in str(exc):
                raise
            CACHE_FALLBACKS.append(fn.__qualname__)
            flags = dict(JIT_FLAGS, cache=False)
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                return njit(*args, **flags)(fn)
    return decorate


def inline_copy(fn):
    """A copy of the numba function (or plain function) ``fn`` that numba inlines into its
    callers (``inline="always"``, at the IR level; the same operations, so the same
    results): a call between separately compiled functions with array arguments costs
    ~70 ns. Not cached on its own (its callers are)."""
    py = getattr(fn, "py_func", fn)
    return njit(**dict(JIT_FLAGS, cache=False), inline="always")(py)


class SpliceError(ValueError):
    """A function :func:`splice_calls` cannot paste (its shape, or a name it would shadow)."""


def _function_def(fn) -> ast.FunctionDef:
    """The ``def`` of the plain (or numba) function ``fn``, line numbers of its file."""
    py = getattr(fn, "py_func", fn)
    lines, first = inspect.getsourcelines(py)
    tree = ast.parse(textwrap.dedent("".join(lines)))
    ast.increment_lineno(tree, first - 1)
    node = tree.body[0]
    if not isinstance(node, ast.FunctionDef):
        raise SpliceError(f"splice: {py.__qualname__} is not a plain def")
    node.decorator_list = []
    return node


def _callee_body(fn) -> tuple[list[str], list[ast.stmt], ast.expr | None, set[str], set[str]]:
    """(parameters, body without the docstring and the final return, the returned expression,
    the names it binds, the names it reads) of a callee :func:`splice_calls` can paste: plain
    positional parameters, one ``return`` at most and only as its last statement, no nested
    scopes."""
    node = _function_def(fn)
    name = node.name
    a = node.args
    if a.vararg or a.kwarg or a.kwonlyargs or a.defaults or a.posonlyargs:
        raise SpliceError(f"splice: {name} must take plain positional parameters")
    body = list(node.body)
    if body and isinstance(body[0], ast.Expr) and isinstance(body[0].value, ast.Constant) \
            and isinstance(body[0].value.value, str):
        body = body[1:]
    value = None
    if body and isinstance(body[-1], ast.Return):
        value = body.pop().value
    bound, read = set(), set()
    for stmt in body + ([ast.Expr(value)] if value is not None else []):
        for sub in ast.walk(stmt):
            if isinstance(sub, (ast.Return, ast.FunctionDef, ast.AsyncFunctionDef,
                                ast.Lambda, ast.ClassDef, ast.Global, ast.Nonlocal,
                                ast.Yield, ast.YieldFrom, ast.ListComp, ast.SetComp,
                                ast.DictComp, ast.GeneratorExp)):
                raise SpliceError(f"splice: {name} has a {type(sub).__name__} (allowed: one "
                                  f"return as the last statement, no nested scopes)")
            if isinstance(sub, ast.Name):
                (bound if isinstance(sub.ctx, ast.Store) else read).add(sub.id)
    return [p.arg for p in a.args], body, value, bound, read


class _Rename(ast.NodeTransformer):
    def __init__(self, names: dict[str, str], lineno: int):
        self.names, self.lineno = names, lineno

    def visit_Name(self, node):
        if node.id in self.names:
            node = ast.Name(id=self.names[node.id], ctx=node.ctx)
        return node

    def generic_visit(self, node):
        node = super().generic_visit(node)
        if hasattr(node, "lineno"):            # tracebacks point at the call
            node.lineno = node.end_lineno = self.lineno
        return node


def _paste(stmt: ast.stmt, call: ast.Call, fn, namespace: dict, taken: set[str]) -> list:
    """The statements that replace ``stmt`` (``targets = fn(args)`` or ``fn(args)``)."""
    py = getattr(fn, "py_func", fn)
    params, body, value, bound, read = _callee_body(fn)
    if call.keywords or len(call.args) != len(params) \
            or any(isinstance(x, ast.Starred) for x in call.args):
        raise SpliceError(f"splice: the call of {py.__name__} at line {stmt.lineno} must pass "
                          f"its {len(params)} parameters by position")
    prefix = f"{py.__name__}__"
    names, pre = {}, []
    for param, arg in zip(params, call.args):
        if isinstance(arg, ast.Name) and param not in bound:
            names[param] = arg.id               # the caller's variable itself
        else:
            names[param] = prefix + param       # evaluated once, in order, as a call does
            pre.append(ast.Assign(targets=[ast.Name(id=prefix + param, ctx=ast.Store())],
                                  value=arg, lineno=stmt.lineno))
    for local in bound - set(params):
        names[local] = prefix + local
    clash = {v for v in names.values() if v.startswith(prefix)} & taken
    if clash:
        raise SpliceError(f"splice: {py.__name__}'s locals would shadow {sorted(clash)}")
    for glob in read - bound - set(params):
        if glob in py.__globals__:
            want = py.__globals__[glob]
        elif hasattr(builtins, glob):
            want = getattr(builtins, glob)
        else:
            raise SpliceError(f"splice: {py.__name__} reads {glob!r}, bound nowhere")
        have = namespace.get(glob, want)
        if have is not want:
            raise SpliceError(f"splice: {py.__name__} reads the global {glob!r}, which the "
                              f"kernel's namespace binds to another object")
        if glob in py.__globals__:
            namespace[glob] = want
    rename = _Rename(names, stmt.lineno)
    out = pre + [rename.visit(copy.deepcopy(s)) for s in body]
    if value is not None:
        value = rename.visit(copy.deepcopy(value))
        out.append(ast.Assign(targets=stmt.targets, value=value, lineno=stmt.lineno)
                   if isinstance(stmt, ast.Assign) else ast.Expr(value, lineno=stmt.lineno))
    return out


class _Splice(ast.NodeTransformer):
    def __init__(self, callees: dict, namespace: dict, taken: set[str]):
        self.callees, self.namespace, self.taken, self.done = callees, namespace, taken, set()

    def _call(self, stmt):
        call = stmt.value
        if isinstance(call, ast.Call) and isinstance(call.func, ast.Name) \
                and call.func.id in self.callees:
            if isinstance(stmt, ast.Assign) and len(stmt.targets) != 1:
                return None
            self.done.add(call.func.id)
            return _paste(stmt, call, self.callees[call.func.id], self.namespace, self.taken)
        return None

    def visit_Assign(self, node):
        return self._call(node) or node

    def visit_Expr(self, node):
        return self._call(node) or node


def splice_calls(template, callees: dict, namespace: dict):
    """A copy of the plain function ``template`` with the body of each function in
    ``callees`` (name -> function, numba or plain) pasted in place of its calls, as a
    statement ``targets = name(args)`` or ``name(args)``, its locals renamed
    ``<name>__<local>``, its parameters the caller's variables (an argument that is not a
    plain name, or a parameter the callee rebinds, is evaluated into a local first, in the
    order of the call), its ``return`` assigned to the targets. The copy's globals are
    ``namespace`` (the callee's globals are added to it; a global that ``namespace`` binds
    to another object is refused). Source-level inlining: the compiled kernel is the one
    with the callee written in (numba's IR inlining, :func:`inline_copy`, of a function
    with array arguments costs ~3 % of the Fig. 9 loop, docs/simulator.md).

    Raises
    ------
    SpliceError : a callee not called in ``template``, or one of a shape it cannot paste
        (not plain positional parameters, a return before the end, nested scopes).
    """
    node = _function_def(template)
    taken = {n.id for n in ast.walk(node) if isinstance(n, ast.Name)} \
        | {a.arg for a in node.args.args}
    splice = _Splice(dict(callees), namespace, taken)
    node = splice.visit(node)
    missing = set(callees) - splice.done
    if missing:
        raise SpliceError(f"splice: {sorted(missing)} not called as a statement in "
                          f"{template.__name__}")
    module = ast.fix_missing_locations(ast.Module(body=[node], type_ignores=[]))
    code = compile(module, inspect.getsourcefile(template), "exec")
    scope: dict = {}
    exec(code, namespace, scope)                # noqa: S102  (our own parsed source)
    fn = scope[node.name]
    fn.__module__ = template.__module__
    return fn
