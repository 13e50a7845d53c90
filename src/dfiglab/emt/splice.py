"""Source-level inlining of the kernels' shared steps: :func:`splice_calls` pastes a step's
body into its caller's source before numba sees it, so the kernel compiled is the one with
the step written in (numba's IR inlining, :func:`dfiglab.emt.jit.inline_copy`, of a function
with array arguments cost ~3 % of the single-turbine Fig. 9 loop and 1.4-2.5x of the
network's, docs/simulator.md and docs/networks.md); :func:`inline_calls` builds the same
kernel by IR inlining, to measure and test the splice against.
"""

from __future__ import annotations

import ast
import builtins
import copy
import inspect
import textwrap
import types

from dfiglab.emt.jit import inline_copy

__all__ = ["splice_calls", "inline_calls", "SpliceError"]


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


_SCOPES = (ast.FunctionDef, ast.AsyncFunctionDef, ast.Lambda, ast.ClassDef, ast.Global,
           ast.Nonlocal, ast.Yield, ast.YieldFrom, ast.ListComp, ast.SetComp, ast.DictComp,
           ast.GeneratorExp)


def _callee_body(fn) -> tuple[list[str], list[ast.stmt], set[str], set[str]]:
    """(parameters, body without the docstring, the names it binds, the names it reads) of
    a callee :func:`splice_calls` can paste: plain positional parameters, no nested
    scopes (where its returns may stand depends on the call, :func:`_tail`)."""
    node = _function_def(fn)
    name = node.name
    a = node.args
    if a.vararg or a.kwarg or a.kwonlyargs or a.defaults or a.posonlyargs:
        raise SpliceError(f"splice: {name} must take plain positional parameters")
    body = list(node.body)
    if body and isinstance(body[0], ast.Expr) and isinstance(body[0].value, ast.Constant) \
            and isinstance(body[0].value.value, str):
        body = body[1:]
    bound, read = set(), set()
    for stmt in body:
        for sub in ast.walk(stmt):
            if isinstance(sub, _SCOPES):
                raise SpliceError(f"splice: {name} has a {type(sub).__name__} (allowed: no "
                                  f"nested scopes)")
            if isinstance(sub, ast.Name):
                (bound if isinstance(sub.ctx, ast.Store) else read).add(sub.id)
    return [p.arg for p in a.args], body, bound, read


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


def _has_return(stmts) -> bool:
    return any(isinstance(n, ast.Return) for s in stmts for n in ast.walk(s))


def _always_returns(stmts) -> bool:
    """Every path through ``stmts`` ends in a ``return`` (of ``if`` branches only)."""
    if not stmts:
        return False
    last = stmts[-1]
    if isinstance(last, ast.Return):
        return True
    return isinstance(last, ast.If) and _always_returns(last.body) \
        and _always_returns(last.orelse)


def _tail(stmts: list, emit, name: str) -> list:
    """``stmts`` with each ``return x`` replaced by ``emit(x)`` (``x`` None for a bare
    return or the end of the body): a return ending an ``if`` branch takes the statements
    after the ``if`` into the other branch (``if c: return a`` / ``rest`` becomes ``if c:
    emit(a) else: rest``), the same paths without a jump. A return inside a loop (or in a
    branch that can also fall through) has no such form: refused."""
    out = []
    for i, s in enumerate(stmts):
        if isinstance(s, ast.Return):
            return out + emit(s.value)
        if isinstance(s, ast.If) and _has_return([s]):
            rest = stmts[i + 1:]
            if _always_returns(s.body):
                body, orelse = _tail(s.body, emit, name), _tail(s.orelse + rest, emit, name)
            elif _always_returns(s.orelse):
                body, orelse = _tail(s.body + rest, emit, name), _tail(s.orelse, emit, name)
            else:
                raise SpliceError(f"splice: {name} has a Return in a branch that can also "
                                  f"fall through (line {s.lineno})")
            return out + [ast.If(test=s.test, body=body or [ast.Pass()], orelse=orelse)]
        if _has_return([s]):
            raise SpliceError(f"splice: {name} has a Return inside a {type(s).__name__} "
                              f"(allowed there only where the caller returns its result)")
        out.append(s)
    return out + emit(None)


class _Context:
    """What one :func:`splice_calls` needs while it walks the template."""

    def __init__(self, callees, namespace, taken, local, rebound, template):
        self.callees, self.namespace, self.taken = callees, namespace, taken
        self.local, self.rebound, self.template = local, rebound, template
        self.done: set[str] = set()
        self.counter = 0

    def is_call(self, node) -> bool:
        return isinstance(node, ast.Call) and isinstance(node.func, ast.Name) \
            and node.func.id in self.callees


_PURE = (ast.Name, ast.Constant, ast.BinOp, ast.UnaryOp, ast.Compare, ast.Tuple,
         ast.Attribute, ast.BoolOp, ast.IfExp, ast.expr_context, ast.operator, ast.unaryop,
         ast.cmpop, ast.boolop)
"""Nodes whose value no call can change (a subscript or a call can be)."""


def _hoist(expr, ctx: _Context, stack: tuple) -> tuple[list, ast.expr]:
    """(statements, expression): each call of a callee inside ``expr`` evaluated first into
    a local ``<name>__r<n>`` (then pasted), where that keeps the order of evaluation: only
    names, constants and operators evaluated before it; never in the branches of ``x if c
    else y`` or after the first operand of ``and`` / ``or``."""
    pre: list = []
    impure = [False]

    def visit(node, conditional):
        if ctx.is_call(node):
            name = node.func.id
            if conditional:
                raise SpliceError(f"splice: the call of {name} at line {node.lineno} is "
                                  f"conditional (x if c else y, and, or): write it as a "
                                  f"statement")
            node.args = [visit(a, conditional) for a in node.args]
            if impure[0]:
                raise SpliceError(f"splice: the call of {name} at line {node.lineno} follows "
                                  f"a subscript or call it could change: write it as a "
                                  f"statement")
            tmp = f"{name}__r{ctx.counter}"
            ctx.counter += 1
            pre.append(ast.Assign(targets=[ast.Name(id=tmp, ctx=ast.Store())], value=node,
                                  lineno=node.lineno))
            return ast.Name(id=tmp, ctx=ast.Load())
        if isinstance(node, ast.IfExp):
            node.test = visit(node.test, conditional)
            node.body, node.orelse = visit(node.body, True), visit(node.orelse, True)
            return node
        if isinstance(node, ast.BoolOp):
            node.values = [visit(v, conditional or k > 0) for k, v in enumerate(node.values)]
            return node
        scope = isinstance(node, _SCOPES)
        for field, old in ast.iter_fields(node):
            if isinstance(old, list):
                setattr(node, field, [visit(x, conditional or scope)
                                      if isinstance(x, ast.AST) else x for x in old])
            elif isinstance(old, ast.AST):
                setattr(node, field, visit(old, conditional or scope))
        if not isinstance(node, _PURE):
            impure[0] = True
        return node

    expr = visit(expr, False)
    return _splice_block(pre, ctx, stack), expr


def _uses_callee(node, ctx: _Context) -> str | None:
    for sub in ast.walk(node):
        if isinstance(sub, ast.Name) and sub.id in ctx.callees:
            return sub.id
    return None


def _splice_block(stmts: list, ctx: _Context, stack: tuple) -> list:
    out = []
    for s in stmts:
        out.extend(_splice_stmt(s, ctx, stack))
    return out


def _splice_stmt(s, ctx: _Context, stack: tuple) -> list:
    """The statements that replace ``s``: its callee calls pasted (and hoisted out of
    expressions), recursively into compound statements."""
    pre: list = []
    if isinstance(s, ast.If):
        pre, s.test = _hoist(s.test, ctx, stack)
    elif isinstance(s, ast.For):
        pre, s.iter = _hoist(s.iter, ctx, stack)
    if isinstance(s, (ast.If, ast.For, ast.While)):
        if isinstance(s, ast.While) and _uses_callee(s.test, ctx):
            raise SpliceError(f"splice: {_uses_callee(s.test, ctx)} is called in a while "
                              f"test (line {s.lineno})")
        s.body = _splice_block(s.body, ctx, stack)
        s.orelse = _splice_block(s.orelse, ctx, stack)
        return pre + [s]
    value = getattr(s, "value", None)
    if isinstance(s, (ast.Assign, ast.Expr, ast.Return)) and value is not None:
        targets = getattr(s, "targets", [])
        if any(_uses_callee(t, ctx) for t in targets):
            raise SpliceError(f"splice: a callee is called in an assignment target at line "
                              f"{s.lineno}")
        if ctx.is_call(value):
            if len(targets) > 1:
                raise SpliceError(f"splice: the call of {value.func.id} at line {s.lineno} "
                                  f"has chained targets")
            args = ast.Tuple(elts=value.args, ctx=ast.Load())
            pre, args = _hoist(args, ctx, stack)
            value.args = args.elts
            return pre + _paste(s, value, ctx, stack)
        pre, s.value = _hoist(value, ctx, stack)
        return pre + [s]
    if isinstance(s, ast.AugAssign) and isinstance(s.target, ast.Name):
        pre, s.value = _hoist(s.value, ctx, stack)
        return pre + [s]
    name = _uses_callee(s, ctx)
    if name:
        raise SpliceError(f"splice: {name} is used in a {type(s).__name__} at line "
                          f"{s.lineno} (pasted: calls as statements or in expressions)")
    return [s]


def _paste(stmt: ast.stmt, call: ast.Call, ctx: _Context, stack: tuple) -> list:
    """The statements that replace ``stmt`` (``target = fn(args)``, ``fn(args)`` or
    ``return fn(args)``), the pasted body's own callee calls pasted in turn."""
    fn = ctx.callees[call.func.id]
    py = getattr(fn, "py_func", fn)
    if call.func.id in stack:
        raise SpliceError(f"splice: {call.func.id} calls itself through {list(stack)}")
    params, body, bound, read = _callee_body(fn)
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
    clash = {v for v in names.values() if v.startswith(prefix)} & ctx.taken
    if clash:
        raise SpliceError(f"splice: {py.__name__}'s locals would shadow {sorted(clash)}")
    for glob in read - bound - set(params) - set(ctx.callees):
        if glob in ctx.local:
            raise SpliceError(f"splice: {py.__name__} reads the global {glob!r}, a local of "
                              f"{ctx.template}")
        if glob in py.__globals__:
            want = py.__globals__[glob]
        elif hasattr(builtins, glob):
            want = getattr(builtins, glob)
        else:
            raise SpliceError(f"splice: {py.__name__} reads {glob!r}, bound nowhere")
        have = ctx.namespace.get(glob, want)
        if have is not want and glob not in ctx.rebound:
            raise SpliceError(f"splice: {py.__name__} reads the global {glob!r}, which the "
                              f"kernel's namespace binds to another object")
        if glob in py.__globals__ and glob not in ctx.namespace:
            ctx.namespace[glob] = want
    ctx.done.add(call.func.id)
    rename = _Rename(names, stmt.lineno)
    body = [rename.visit(copy.deepcopy(s)) for s in body]
    if isinstance(stmt, ast.Return):            # the callee's returns are the caller's
        if not _always_returns(body):
            body.append(ast.Return(value=None, lineno=stmt.lineno))
    elif isinstance(stmt, ast.Assign):
        def emit(value):
            if value is None:
                raise SpliceError(f"splice: {py.__name__} returns nothing on a path; its "
                                  f"result is assigned at line {stmt.lineno}")
            return [ast.Assign(targets=copy.deepcopy(stmt.targets), value=value,
                               lineno=stmt.lineno)]
        body = _tail(body, emit, py.__name__)
    else:
        body = _tail(body, lambda value: [] if value is None
                     else [ast.Expr(value, lineno=stmt.lineno)], py.__name__)
    return pre + _splice_block(body, ctx, stack + (call.func.id,))


def splice_calls(template, callees: dict, namespace: dict, *, strict: bool = True,
                 rebound=()):
    """A copy of the plain function ``template`` with the body of each function in
    ``callees`` (name -> function, numba or plain) pasted in place of its calls, its
    locals renamed ``<name>__<local>``, its parameters the caller's variables (an argument
    that is not a plain name, or a parameter the callee rebinds, is evaluated into a local
    first, in the order of the call), recursively (a pasted body's calls of callees are
    pasted in turn).

    A call may stand as a statement ``target = name(args)``, ``name(args)`` or ``return
    name(args)``, or inside an expression (``name(args)[i]``, ``a * name(args)``, ...): it
    is hoisted into ``<name>__r<n> = name(args)`` before the statement when that keeps the
    order of evaluation (only names, constants and operators evaluated before it, not in
    a branch of ``x if c else y`` or a later operand of ``and`` / ``or``). The callee's
    ``return x`` becomes ``target = x`` (``if c: return a`` / ``rest`` becomes ``if c:
    target = a else: rest``); where the caller returns the result, the callee's returns
    are kept. The copy's globals are ``namespace`` (the callees' globals are added to it;
    a global that ``namespace`` binds to another object is refused, but for the names in
    ``rebound``). Source-level inlining: the compiled kernel is the one with the callee
    written in (numba's IR inlining, :func:`inline_copy`, of a function with array
    arguments costs ~3 % of the Fig. 9 loop, docs/simulator.md).

    Raises
    ------
    SpliceError : with ``strict``, a callee not called in ``template``; a callee of a
        shape it cannot paste (not plain positional parameters, nested scopes, a return
        inside a loop where the result is assigned, a return in a branch that can fall
        through), a call it cannot hoist (conditional, after a subscript or call), a
        callee used other than called, a callee reading a global that is the template's
        local or that ``namespace`` binds to another object, a recursion.
    """
    node = _function_def(template)
    taken = {n.id for n in ast.walk(node) if isinstance(n, ast.Name)} \
        | {a.arg for a in node.args.args}
    for fn in callees.values():
        taken |= {n.id for n in ast.walk(_function_def(fn)) if isinstance(n, ast.Name)}
    local = {n.id for n in ast.walk(node) if isinstance(n, ast.Name)
             and isinstance(n.ctx, ast.Store)} | {a.arg for a in node.args.args}
    ctx = _Context(dict(callees), namespace, taken, local, set(rebound), template.__name__)
    node.body = _splice_block(node.body, ctx, (node.name,))
    left = _uses_callee(node, ctx)
    if left:
        raise SpliceError(f"splice: {left} is used in {template.__name__} other than called")
    missing = set(callees) - ctx.done
    if strict and missing:
        raise SpliceError(f"splice: {sorted(missing)} not called in {template.__name__}")
    module = ast.fix_missing_locations(ast.Module(body=[node], type_ignores=[]))
    code = compile(module, inspect.getsourcefile(template), "exec")
    scope: dict = {}
    exec(code, namespace, scope)                # noqa: S102  (our own parsed source)
    fn = scope[node.name]
    fn.__module__ = template.__module__
    return fn


def inline_calls(template, callees: dict, namespace: dict, *, strict: bool = True,
                 rebound=()):
    """:func:`splice_calls`' counterpart by numba's IR inlining (to measure the splice
    against, same arguments): ``namespace[name]`` <- an inlined copy (:func:`inline_copy`)
    of each callee, a plain function first given ``namespace`` as its globals (a
    template); returns ``template`` with ``namespace`` as its globals."""
    del strict, rebound
    for name, fn in callees.items():
        if not hasattr(fn, "py_func"):
            fn = _rebind(fn, namespace)
        namespace[name] = inline_copy(fn)
    return _rebind(template, namespace)


def _rebind(fn, namespace: dict):
    out = types.FunctionType(fn.__code__, namespace, fn.__name__, fn.__defaults__)
    out.__qualname__, out.__doc__, out.__module__ = fn.__qualname__, fn.__doc__, fn.__module__
    return out
