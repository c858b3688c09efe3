"""Checkers of docs/cli.md against build_parser() and of docs/api.md against the code's signatures."""

from __future__ import annotations

import argparse
import ast
import contextlib
import importlib
import inspect
import io
import pkgutil
import re
import shlex
import sys

OPTION = re.compile(r"--[a-z][a-z0-9-]*")
CHOICES = re.compile(r"(--[a-z][a-z0-9-]*)[ =]([\w.-]+(?:\|[\w.-]+)+)")
CODE_SPAN = re.compile(r"`([^`]+)`")


# ---------------------------------------------------------------- docs/cli.md


def parser_commands(parser: argparse.ArgumentParser) -> dict[str, argparse.ArgumentParser]:
    """Every leaf sub-command of ``parser`` ("run", "sweep run", ...) to its parser."""
    found: dict[str, argparse.ArgumentParser] = {}

    def walk(p: argparse.ArgumentParser, path: tuple[str, ...]) -> None:
        subs = [a for a in p._actions if isinstance(a, argparse._SubParsersAction)]
        if not subs and path:
            found[" ".join(path)] = p
        for action in subs:
            for name, child in action.choices.items():
                walk(child, (*path, name))

    walk(parser, ())
    return found


def parser_options(p: argparse.ArgumentParser) -> dict[str, argparse.Action]:
    """Option string to action, without -h/--help and the options hidden from the help
    (a deprecated alias)."""
    return {s: a for a in p._actions if not isinstance(a, argparse._HelpAction)
            and a.help != argparse.SUPPRESS for s in a.option_strings if s.startswith("--")}


def _subcommand_choices(p: argparse.ArgumentParser) -> list[str] | None:
    for a in p._actions:
        if isinstance(a, argparse._SubParsersAction):
            return list(a.choices)
    return None


def _sections(text: str) -> tuple[str, list[tuple[str, str]]]:
    """The text before the first ``## `` heading, and (title, body) of each ``## `` section."""
    parts = re.split(r"^## (.+)\n", text, flags=re.M)
    return parts[0], [(parts[i].strip(), parts[i + 1]) for i in range(1, len(parts), 2)]


def _indented_blocks(body: str) -> list[tuple[int, str]]:
    """(line index of its first line, text) of each block of 4-space indented lines."""
    lines = body.split("\n")
    blocks, current, start = [], [], 0
    for i, line in enumerate(lines + [""]):
        if line.startswith("    ") and not line.lstrip().startswith("|"):
            if not current:
                start = i
            current.append(line[4:])
        elif current:
            blocks.append((start, "\n".join(current)))
            current = []
    return blocks


def _usage_block(body: str) -> str:
    """The indented block right below a section's heading (only blank lines between)."""
    for start, block in _indented_blocks(body):
        if all(not line.strip() for line in body.split("\n")[:start]):
            return block
        break
    return ""


def _option_tables(text: str) -> list[tuple[int, list[tuple[str, str]]]]:
    """(offset, [(first cell, second cell)]) of every ``| option | meaning |`` table."""
    tables = []
    for m in re.finditer(r"^\| option \| meaning \|\n\|[-|]+\|\n((?:\|.*\n?)*)", text, re.M):
        rows = []
        for line in m.group(1).splitlines():
            cells = re.split(r"(?<!\\)\|", line.strip())[1:-1]
            rows.append((cells[0].replace("\\|", "|"), "|".join(cells[1:]).replace("\\|", "|")))
        tables.append((m.start(), rows))
    return tables


def _example_lines(body: str, usage: str) -> list[str]:
    """Each ``scara-cosim ...`` command line of the indented blocks but the usage block."""
    commands = []
    for _, block in _indented_blocks(body):
        if block == usage:
            continue
        joined = re.sub(r"\\\n\s*", " ", block)
        for line in joined.splitlines():
            words = shlex.split(line, comments=True)
            while words and re.fullmatch(r"[A-Z_]+=\S*", words[0]):
                words.pop(0)
            if words and words[0] == "scara-cosim":
                commands.append(" ".join(shlex.quote(w) for w in words))
    return commands


def _check_choices(where: str, text: str, options: dict[str, argparse.Action]) -> list[str]:
    problems = []
    for opt, listed in CHOICES.findall(text):
        action = options.get(opt)
        if action is None:
            continue  # reported as an unknown option
        real = None if action.choices is None else {str(c) for c in action.choices}
        if real != set(listed.split("|")):
            problems.append(f"{where}: docs/cli.md gives {opt} the choices {listed}, the parser "
                            f"{'none' if real is None else '|'.join(map(str, action.choices))}")
    return problems


def _check_positional_choices(where: str, usage: str, p: argparse.ArgumentParser) -> list[str]:
    documented = [m.split(",") for m in re.findall(r"\{([^}]*)\}", usage)]
    real = [[str(c) for c in a.choices] for a in p._actions
            if not a.option_strings and a.choices is not None
            and not isinstance(a, argparse._SubParsersAction)]
    subs = _subcommand_choices(p)
    if subs is not None:
        real.append(subs)
    if documented != real:
        return [f"{where}: the usage in docs/cli.md gives the choices "
                f"{', '.join('{' + ','.join(d) + '}' for d in documented) or 'none'}, the parser "
                f"{', '.join('{' + ','.join(r) + '}' for r in real) or 'none'}"]
    return []


def check_cli_doc(text: str, parser: argparse.ArgumentParser) -> list[str]:
    """Every difference between the options docs/cli.md documents and those of ``parser``.

    A command's documented options are those of its section's usage block (the indented
    block right below its ``## <command>`` heading), of its ``| option | meaning |``
    tables, and of the shared tables above the first section that name it (in the
    paragraph before the table, or in a row's "also on `<command>`").
    """
    problems: list[str] = []
    commands = parser_commands(parser)
    preamble, sections = _sections(text)
    by_title = {title: body for title, body in sections}

    top = next((b for _, b in _indented_blocks(preamble) if b.startswith(parser.prog)), "")
    problems += _check_positional_choices(parser.prog, top, parser)

    shared: dict[str, dict[str, str]] = {c: {} for c in commands}
    for offset, rows in _option_tables(preamble):
        paragraph = preamble[:offset].rstrip().split("\n\n")[-1]
        named = [c for c in CODE_SPAN.findall(paragraph) if c in commands]
        for cell, meaning in rows:
            also = [c for c in re.findall(r"also on ((?:`[^`]+`(?:,\s*|\s+and\s+)?)+)", meaning)
                    for c in CODE_SPAN.findall(c) if c in commands]
            for command in {*named, *also}:
                for opt in OPTION.findall(cell):
                    shared[command][opt] = cell

    for command, sub in commands.items():
        where = f"{parser.prog} {command}"
        if command not in by_title:
            problems.append(f"{where}: docs/cli.md has no section '## {command}'")
            continue
        body = by_title[command]
        real = parser_options(sub)
        usage = _usage_block(body)
        own_tables = _option_tables(body)
        documented = set(OPTION.findall(usage)) | set(shared[command])
        for _, rows in own_tables:
            for cell, _ in rows:
                documented |= set(OPTION.findall(cell))
        for opt in sorted(set(real) - documented):
            problems.append(f"{where}: {opt} is an option of the parser that docs/cli.md does "
                            "not document")
        for opt in sorted(documented - set(real)):
            problems.append(f"{where}: docs/cli.md documents {opt}, which the parser does not have")
        # An option named anywhere else in the section's text must exist too.
        prose = body.replace(usage, "") if usage else body
        for span in CODE_SPAN.findall(prose):
            if span.startswith("--"):
                opt = OPTION.match(span).group(0)
                if opt not in real and opt not in documented:
                    problems.append(f"{where}: docs/cli.md names {opt}, which the parser does "
                                    "not have")
        tables_text = "\n".join(c for _, rows in own_tables for c, _ in rows)
        problems += _check_choices(where, "\n".join([usage, tables_text, *shared[command].values()]),
                                   real)
        if usage:
            problems += _check_positional_choices(where, usage, sub)
    return problems


def check_cli_examples(text: str, parser: argparse.ArgumentParser) -> list[str]:
    """Each example command line of a command section that the parser refuses."""
    problems = []
    _, sections = _sections(text)
    for title, body in sections:
        for line in _example_lines(body, _usage_block(body)):
            err = io.StringIO()
            try:
                with contextlib.redirect_stderr(err):
                    parser.parse_args(shlex.split(line)[1:])
            except SystemExit:
                message = err.getvalue().strip().splitlines()[-1:] or ["exit"]
                problems.append(f"## {title}: the example `{line}` does not parse: {message[0]}")
    return problems


# ---------------------------------------------------------------- docs/api.md


class _Unresolved(Exception):
    pass


# Callables the page describes that are the reader's, not the package's.
NOT_THE_PACKAGES = {
    "progress": "the progress callback a caller passes",
    "func": "the function a caller maps over items",
    "law": "the law function a controller of one's own defines",
}


def page_namespace(text: str) -> dict[str, object]:
    """The names the page's ```python blocks import (only the imports are run), and under
    its dotted name each module they import from."""
    namespace: dict[str, object] = {}
    for block in re.findall(r"```python\n(.*?)```", text, re.S):
        for node in ast.walk(ast.parse(block)):
            if isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
                module = importlib.import_module(node.module)
                namespace[node.module] = module
                for alias in node.names:
                    namespace[alias.asname or alias.name] = getattr(module, alias.name)
            elif isinstance(node, ast.Import):
                for alias in node.names:
                    importlib.import_module(alias.name)
                    namespace[alias.asname or alias.name.split(".")[0]] = (
                        sys.modules[alias.name if alias.asname else alias.name.split(".")[0]])
    return namespace


def _attribute(owner, name: str):
    """(object, drop_self): ``owner.name``; drop_self when it is a plain function of a class."""
    value = getattr(owner, name)
    if inspect.isclass(owner):
        static = inspect.getattr_static(owner, name)
        return value, inspect.isfunction(static)
    return value, False


def resolve(dotted: str, namespace: dict[str, object]):
    """(object, drop_self) that a dotted name of the page means.

    Tried in order: a name the page imports; a full import path; a receiver that is a
    class's name in lower case (``engine.map`` is ``Engine.map``); a bare name that
    exactly one module the page imports from defines (``built_fmu`` beside ``fmu_path``),
    or else exactly one imported class (``torque`` is ``Controller.torque``).
    """
    head, *rest = dotted.split(".")
    classes = {k: v for k, v in namespace.items() if inspect.isclass(v)}
    if head in namespace:
        obj, drop = namespace[head], False
    else:
        obj = None
        for i in range(len(dotted.split(".")) - 1, 0, -1):
            module_name = ".".join(dotted.split(".")[:i])
            try:
                obj = importlib.import_module(module_name)
            except ImportError:
                continue
            rest, drop = dotted.split(".")[i:], False
            break
        if obj is None:
            lowered = [c for k, c in classes.items() if k.lower() == head]
            if len(lowered) == 1 and rest:
                obj, drop = lowered[0], False
            elif not rest and len(defined := {id(vars(m)[head]): vars(m)[head] for k, m in
                                               namespace.items() if "." in k
                                               and head in vars(m)}) == 1:
                obj, drop = defined.popitem()[1], False
            elif not rest:
                owners = {klass for c in classes.values() for klass in c.__mro__
                          if head in vars(klass)}
                if len(owners) != 1:
                    raise _Unresolved(dotted)
                obj, rest = owners.pop(), [head]
            else:
                raise _Unresolved(dotted)
    for name in rest:
        if not hasattr(obj, name):
            raise _Unresolved(dotted)
        obj, drop = _attribute(obj, name)
    return obj, drop


def _split_call(span: str) -> tuple[str, str, str] | None:
    """(name, text between the parentheses, what follows) of ``name(...)...``, else None."""
    m = re.match(r"([A-Za-z_][\w.]*)\(", span)
    if not m:
        return None
    depth = 0
    for i in range(m.end() - 1, len(span)):
        depth += {"(": 1, ")": -1}.get(span[i], 0)
        if depth == 0:
            rest = span[i + 1:].strip()
            if rest and not rest.startswith("->"):
                return None
            return m.group(1), span[m.end():i], rest
    return None


def documented_signatures(text: str) -> list[tuple[str, str]]:
    """(name, parameter text) of every code span of the page's prose written as a signature:
    ``name(params)`` whose params are a parameter list (not a call with values)."""
    prose = re.sub(r"```.*?```", "", text, flags=re.S)
    found = []
    for span in CODE_SPAN.findall(prose):
        span = " ".join(span.split())
        split = _split_call(span)
        if split is None or not split[1].strip():
            continue
        try:
            ast.parse(f"def _f({split[1]}): pass")
        except SyntaxError:
            continue
        found.append((split[0], split[1]))
    return found


def documented_calls(text: str) -> list[tuple[str, str]]:
    """(name, argument text) of the prose's code spans written as calls with values, or
    with no argument: ``built_fmu(3)``, ``fmu_path()``."""
    prose = re.sub(r"```.*?```", "", text, flags=re.S)
    found = []
    for span in CODE_SPAN.findall(prose):
        span = " ".join(span.split())
        split = _split_call(span)
        if split is None or split[2]:
            continue
        if split[1].strip():
            try:
                ast.parse(f"def _f({split[1]}): pass")
                continue  # a signature
            except SyntaxError:
                pass
        found.append((split[0], split[1]))
    return found


_KINDS = {"positional-only": inspect.Parameter.POSITIONAL_ONLY,
          "positional or keyword": inspect.Parameter.POSITIONAL_OR_KEYWORD,
          "*args": inspect.Parameter.VAR_POSITIONAL,
          "keyword-only": inspect.Parameter.KEYWORD_ONLY,
          "**kwargs": inspect.Parameter.VAR_KEYWORD}
_KIND_NAME = {v: k for k, v in _KINDS.items()}
_NO_DEFAULT = inspect.Parameter.empty


def _doc_parameters(params: str) -> list[tuple[str, inspect._ParameterKind, ast.expr | None]]:
    args = ast.parse(f"def _f({params}): pass").body[0].args
    positional = [*args.posonlyargs, *args.args]
    defaults = [None] * (len(positional) - len(args.defaults)) + list(args.defaults)
    out = [(a.arg, inspect.Parameter.POSITIONAL_ONLY if a in args.posonlyargs
            else inspect.Parameter.POSITIONAL_OR_KEYWORD, d) for a, d in zip(positional, defaults)]
    if args.vararg:
        out.append((args.vararg.arg, inspect.Parameter.VAR_POSITIONAL, None))
    out += [(a.arg, inspect.Parameter.KEYWORD_ONLY, d)
            for a, d in zip(args.kwonlyargs, args.kw_defaults)]
    if args.kwarg:
        out.append((args.kwarg.arg, inspect.Parameter.VAR_KEYWORD, None))
    return out


def _real_signature(obj, drop_self: bool) -> inspect.Signature:
    sig = inspect.signature(obj)
    params = list(sig.parameters.values())[1 if drop_self else 0:]
    return sig.replace(parameters=[p.replace(annotation=_NO_DEFAULT) for p in params],
                       return_annotation=inspect.Signature.empty)


def _default_value(node: ast.expr, obj, namespace: dict[str, object]):
    try:
        return ast.literal_eval(node)
    except ValueError:
        target = inspect.unwrap(obj)
        module = sys.modules.get(getattr(target, "__module__", ""), None)
        scope = {**namespace, **(vars(module) if module else {})}
        return eval(compile(ast.Expression(node), "<docs>", "eval"), scope)  # noqa: S307


def _compare(name: str, params: str, obj, drop_self: bool,
             namespace: dict[str, object]) -> str | None:
    real = _real_signature(obj, drop_self)
    doc = _doc_parameters(params)
    header = f"`{name}({params})` in docs/api.md, but the code has `{name}{real}`"
    real_params = list(real.parameters.values())
    if len(doc) != len(real_params):
        return f"{header}: {len(doc)} parameters documented, {len(real_params)} in the code"
    for (doc_name, doc_kind, doc_default), p in zip(doc, real_params):
        if doc_name != p.name:
            return f"{header}: parameter {doc_name!r} is {p.name!r} in the code"
        if doc_kind != p.kind:
            return (f"{header}: {doc_name} is {_KIND_NAME[doc_kind]} in the doc, "
                    f"{_KIND_NAME[p.kind]} in the code")
        if (doc_default is None) != (p.default is _NO_DEFAULT):
            return (f"{header}: {doc_name} has "
                    f"{'no default' if doc_default is None else 'a default'} in the doc")
        if doc_default is not None:
            try:
                value = _default_value(doc_default, obj, namespace)
            except NameError as exc:
                return (f"{header}: {doc_name} defaults to {ast.unparse(doc_default)}, but "
                        f"{exc.name!r} is neither the page's nor the code module's")
            if not (value == p.default
                    and isinstance(value, bool) == isinstance(p.default, bool)):
                return (f"{header}: {doc_name} defaults to {ast.unparse(doc_default)} "
                        f"({value!r}) in the doc, {p.default!r} in the code")
    return None


def check_api_signatures(text: str, namespace: dict[str, object] | None = None) -> list[str]:
    """Every documented signature of the page that differs from the code's, or that names
    nothing; every documented call that the code's signature does not accept."""
    namespace = page_namespace(text) if namespace is None else namespace
    problems = []
    for name, params in documented_signatures(text):
        if name in NOT_THE_PACKAGES:
            continue
        try:
            obj, drop_self = resolve(name, namespace)
        except _Unresolved:
            problems.append(f"`{name}({params})` in docs/api.md names nothing the page imports")
            continue
        problem = _compare(name, params, obj, drop_self, namespace)
        if problem:
            problems.append(problem)
    for name, args in documented_calls(text):
        try:
            obj, drop_self = resolve(name, namespace)
        except _Unresolved:
            if "." in name:
                continue  # a call on a value of an example (`result.to_dict()`)
            problems.append(f"`{name}({args})` in docs/api.md names nothing the page imports")
            continue
        call = ast.parse(f"_f({args})", mode="eval").body
        try:
            _real_signature(obj, drop_self).bind(*call.args, **{k.arg: k.value for k in call.keywords})
        except TypeError as exc:
            problems.append(f"`{name}({args})` in docs/api.md is not a valid call: {exc}")
    return problems


#: Subpackages installed from a folder outside the package's own (setup.py's package_dir):
#: the repository's analysis/ is scara_cosim.analysis.
MAPPED_SUBPACKAGES = {"scara_cosim": ("analysis",)}


def check_api_subpackages(text: str, package) -> list[str]:
    """The subpackages the page lists against those of ``package``."""
    m = re.search(rf"`{package.__name__}` has one subpackage per layer \(([^;)]*)", text)
    if not m:
        return [f"docs/api.md no longer lists the subpackages of {package.__name__}"]
    listed = CODE_SPAN.findall(m.group(1))
    real = sorted({info.name for info in pkgutil.iter_modules(package.__path__) if info.ispkg}
                  | set(MAPPED_SUBPACKAGES.get(package.__name__, ())))
    problems = [f"docs/api.md lists `{n}`, which is no subpackage of {package.__name__}"
                for n in listed if n not in real]
    problems += [f"docs/api.md does not list the subpackage `{n}` of {package.__name__}"
                 for n in real if n not in listed]
    return problems
