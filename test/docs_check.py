r"""Checks that the commands and links shown in README.md and docs/*.md still work (test/test_docs.py).

A *command* is a fenced ``bash`` block's logical line (``\`` continuations joined, split at
``;``, ``&&``, ``|``, ``&``) or an inline code span of prose, that starts with one of this
package's programs:

- a console script of ``setup.py`` (``.venv/bin/perspectivenet-eval``, ``perspectivenet-train``, …),
  ``python -m MODULE`` (or ``torchrun … -m MODULE``) of one, or ``python tools/X.py`` /
  ``python bench/X.py``: the program's own argparse parser (captured as its ``main`` builds it)
  must accept the arguments — all of them, values included, for a fenced line; the flag names
  for an inline span, which often quotes a single flag;
- ``make TARGET``: the target is in the Makefile;
- ``ros2 run perspectivenet_ros EXECUTABLE --ros-args …`` and ``ros2 param set /perspectivenet NAME``:
  the executable is a console script, every ``-p NAME:=VALUE`` a parameter of
  ``perspectivenet_ros/params.py`` (or ROS's own ``qos_overrides.…``);
- ``ros2 launch perspectivenet_ros FILE name:=value``: the file is in ``launch/`` and declares ``name``.

A *link* is ``[text](target)`` or ``![alt](target)`` outside code; a relative target must be a
file of the checkout, and ``#anchor`` a heading of that file (GitHub's slugs).
"""
from __future__ import annotations

import argparse
import ast
import contextlib
import importlib
import importlib.util
import io
import re
import shlex
import sys
from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
PACKAGE = "perspectivenet_ros"
NODE_NAME = "/perspectivenet"
SEPARATORS = {";", "&&", "||", "|", "&", "(", ")", ";;"}
SHELL_KEYWORDS = {"do", "then", "else", "time", "!"}
FENCE = re.compile(r"^```(\w*)[^\n]*\n(.*?)^```", re.S | re.M)
INLINE = re.compile(r"(?<!`)`([^`]+)`(?!`)")
LINK = re.compile(r"!?\[[^\]]*\]\(([^)\s]+)(?:\s+\"[^\"]*\")?\)")
ASSIGNMENT = re.compile(r"^[A-Za-z_][A-Za-z0-9_]*=")


@dataclass(frozen=True)
class Command:
    """One command as the docs show it."""

    path: Path
    line: int
    argv: tuple[str, ...]
    inline: bool  # an inline code span: only flag names are checked

    def where(self) -> str:
        return f"{self.path.relative_to(REPO) if self.path.is_relative_to(REPO) else self.path}:{self.line}"


def markdown_files() -> list[Path]:
    """README.md and every docs/*.md."""
    return [REPO / "README.md"] + sorted((REPO / "docs").glob("*.md"))


@lru_cache(maxsize=None)
def console_scripts() -> dict[str, str]:
    """``{name: "module:function"}`` from setup.py's CONSOLE_SCRIPTS (read, not run)."""
    tree = ast.parse((REPO / "setup.py").read_text())
    for node in tree.body:
        target = node.target if isinstance(node, ast.AnnAssign) else getattr(node, "targets", [None])[0]
        if getattr(target, "id", None) == "CONSOLE_SCRIPTS":
            entries = ast.literal_eval(node.value)
            return {name.strip(): spec.strip() for name, spec in (e.split("=") for e in entries)}
    raise AssertionError("setup.py has no CONSOLE_SCRIPTS")


@lru_cache(maxsize=None)
def make_targets() -> frozenset[str]:
    """Targets of the Makefile (rules whose name is plain text, not a variable)."""
    rule = re.compile(r"^([A-Za-z0-9_.-]+)\s*:(?!=)", re.M)
    return frozenset(rule.findall((REPO / "Makefile").read_text()))


@lru_cache(maxsize=None)
def launch_arguments(name: str) -> frozenset[str] | None:
    """The arguments ``launch/NAME`` declares (one per INPUTS entry and each DeclareLaunchArgument), or None."""
    path = REPO / "launch" / name
    if not path.is_file():
        return None
    tree = ast.parse(path.read_text())
    names = {c.args[0].value for c in ast.walk(tree) if isinstance(c, ast.Call)
             and getattr(c.func, "id", None) == "DeclareLaunchArgument" and c.args
             and isinstance(c.args[0], ast.Constant)}
    for node in tree.body:
        if isinstance(node, ast.Assign) and getattr(node.targets[0], "id", None) == "INPUTS":
            names |= {name for name, _ in ast.literal_eval(node.value)}
    return frozenset(names)


def node_parameters() -> frozenset[str]:
    from perspectivenet_ros.params import SPECS

    return frozenset(SPECS)


# --- extracting commands ---------------------------------------------------------------------------

def _strip_substitutions(text: str) -> str:
    """``$(…)`` (nested too) → ``SUBST``: the docs' command substitutions are not ours to check."""
    out, depth, i = [], 0, 0
    while i < len(text):
        if text.startswith("$(", i):
            if depth == 0:
                out.append("SUBST")
            depth, i = depth + 1, i + 2
            continue
        if depth and text[i] == "(":
            depth += 1
        elif depth and text[i] == ")":
            depth -= 1
        elif not depth:
            out.append(text[i])
        i += 1
    return "".join(out)


def _tokens(text: str) -> list[str] | None:
    lexer = shlex.shlex(_strip_substitutions(text), posix=True, punctuation_chars=";&|()")
    lexer.whitespace_split, lexer.commenters = True, "#"
    try:
        return list(lexer)
    except ValueError:  # an unclosed quote: the logical line goes on
        return None


def _split(tokens: list[str]) -> list[list[str]]:
    commands, current = [], []
    for token in tokens:
        if token in SEPARATORS:
            commands.append(current)
            current = []
        else:
            current.append(token)
    return [c for c in commands + [current] if c]


def _expand(argv: list[str], variables: dict[str, list[str]]) -> list[str]:
    out = []
    for token in argv:
        name = token[1:].strip("{}") if token.startswith("$") else None
        out += variables[name] if name in variables else [token]
    return out


def shell_commands(path: Path, block: str, first_line: int) -> list[Command]:
    """The commands of one fenced shell block (variables assigned in the block are expanded)."""
    found, variables, pending, start = [], {}, "", first_line
    for offset, raw in enumerate(block.split("\n")):
        if not pending:
            start = first_line + offset
        pending += raw
        if pending.endswith("\\"):
            pending = pending[:-1] + " "
            continue
        tokens = _tokens(pending)
        if tokens is None:
            pending += "\n"
            continue
        pending = ""
        for argv in _split(tokens):
            while argv and argv[0] in SHELL_KEYWORDS:
                argv = argv[1:]
            if argv[:1] == ["for"] and len(argv) > 3 and argv[2] == "in":  # the loop variable: its first value
                variables[argv[1]] = [argv[3]]
                continue
            assignments = [t for t in argv if ASSIGNMENT.match(t)]
            if argv and len(assignments) == len(argv):  # VAR=value lines define shell variables
                for token in assignments:
                    name, value = token.split("=", 1)
                    variables[name] = shlex.split(value) or [""]
                continue
            while argv and ASSIGNMENT.match(argv[0]):  # VAR=value in front of a command: its environment
                argv = argv[1:]
            if argv:
                found.append(Command(path, start, tuple(_expand(argv, variables)), inline=False))
    return found


def commands(path: Path, text: str | None = None) -> list[Command]:
    """Every command of a Markdown file that names one of our programs (see the module doc)."""
    text = path.read_text() if text is None else text
    found = []
    for fence in FENCE.finditer(text):
        if fence.group(1) in ("bash", "sh", "shell", "console", ""):
            line = text.count("\n", 0, fence.start(2)) + 1
            found += shell_commands(path, fence.group(2), line)
    prose = FENCE.sub(lambda m: "\n" * m.group(0).count("\n"), text)
    for span in INLINE.finditer(prose):
        tokens = _tokens(span.group(1).replace("\n", " "))
        if tokens:
            line = prose.count("\n", 0, span.start()) + 1
            found += [Command(path, line, tuple(argv), inline=True) for argv in _split(tokens)]
    return [c for c in found if _program(c.argv) is not None]


# --- what a command runs ---------------------------------------------------------------------------

def _program(argv: tuple[str, ...]) -> tuple[str, str, list[str]] | None:
    """``(kind, what, arguments)`` for a command of ours: kind is ``make``, ``ros2``, ``script``
    (what = module:function) or ``file`` (what = a path of the checkout); None for anything else.
    """
    if not argv:
        return None
    head, rest = Path(argv[0]).name, list(argv[1:])
    if head == "make":
        return "make", "", rest
    if head == "ros2" and len(rest) >= 2 and rest[0] in ("run", "launch") and rest[1] == PACKAGE:
        return "ros2", rest[0], rest[2:]
    if head == "ros2" and rest[:3] == ["param", "set", NODE_NAME]:
        return "ros2", "param", rest[3:]
    if head in console_scripts():
        return "script", console_scripts()[head], rest
    if re.fullmatch(r"python3?(\.\d+)?|torchrun", head):
        if "-m" in rest:
            i = rest.index("-m")
            module = rest[i + 1] if i + 1 < len(rest) else ""
            spec = next((s for s in console_scripts().values() if s.split(":")[0] == module), None)
            return ("script", spec, rest[i + 2:]) if spec else None
        if head != "torchrun" and rest and re.match(r"(tools|bench)/[\w-]+\.py$", rest[0]):
            return "file", rest[0], rest[1:]
    return None


class _Captured(Exception):
    def __init__(self, parser: argparse.ArgumentParser) -> None:
        super().__init__(parser.prog)
        self.parser = parser


def _load_main(kind: str, what: str):
    if kind == "script":
        module, function = what.split(":")
        return getattr(importlib.import_module(module), function)
    path = REPO / what
    name = "docs_check_" + re.sub(r"\W", "_", what)
    if name not in sys.modules:
        spec = importlib.util.spec_from_file_location(name, path)
        module = importlib.util.module_from_spec(spec)
        sys.modules[name] = module  # dataclasses look their module up
        sys.path.insert(0, str(path.parent))  # as `python tools/X.py` runs it: its folder first
        try:
            spec.loader.exec_module(module)
        except BaseException:
            del sys.modules[name]
            raise
        finally:
            sys.path.remove(str(path.parent))
    return sys.modules[name].main


@lru_cache(maxsize=None)
def program_parser(kind: str, what: str) -> argparse.ArgumentParser:
    """The argparse parser the program's ``main`` builds: captured at its first parse, before any work."""
    main = _load_main(kind, what)
    original, argv = argparse.ArgumentParser.parse_known_args, sys.argv

    def capture(self, args=None, namespace=None):
        raise _Captured(self)

    argparse.ArgumentParser.parse_known_args = capture
    sys.argv = [what]
    try:
        main()
    except _Captured as captured:
        return captured.parser
    finally:
        argparse.ArgumentParser.parse_known_args, sys.argv = original, argv
    raise AssertionError(f"{what}: main() returned without parsing arguments")


def _parse_problem(parser: argparse.ArgumentParser, args: list[str], inline: bool) -> str | None:
    if inline:  # a span names flags; their values are often left out
        unknown = [a.split("=")[0] for a in args if a.startswith("-") and not re.fullmatch(r"-[\d.]+", a)
                   and a.split("=")[0] not in parser._option_string_actions]
        return f"unknown option(s) {', '.join(unknown)}" if unknown else None
    stderr = io.StringIO()
    try:
        with contextlib.redirect_stderr(stderr), contextlib.redirect_stdout(io.StringIO()):
            parser.parse_args(args)
    except SystemExit as exit_:
        if exit_.code not in (0, None):
            return stderr.getvalue().strip().splitlines()[-1]
    return None


def _ros_args_problem(executable: str, args: list[str]) -> str | None:
    if executable not in console_scripts():
        return f"no executable {executable!r} in package {PACKAGE} (setup.py CONSOLE_SCRIPTS)"
    if "--ros-args" not in args:
        return None
    params = node_parameters()
    ros_args = args[args.index("--ros-args") + 1:]
    for flag, value in zip(ros_args, ros_args[1:]):
        if flag in ("-p", "--param"):
            name = value.split(":=")[0]
            if name not in params and not name.startswith("qos_overrides."):
                return f"-p {name}: not a parameter of the node (perspectivenet_ros/params.py)"
    return None


def check_command(command: Command) -> str | None:
    """What is wrong with ``command`` (one line naming the file, line and command), or None."""
    kind, what, args = _program(command.argv)
    problem = None
    if kind == "make":
        targets = [a for a in args if not a.startswith("-") and "=" not in a]
        missing = [t for t in targets if t not in make_targets()]
        problem = f"no make target {', '.join(missing)}" if missing else None
    elif kind == "ros2" and what == "run":
        problem = _ros_args_problem(args[0] if args else "", args[1:])
    elif kind == "ros2" and what == "param":
        if args and args[0] not in node_parameters():
            problem = f"{args[0]}: not a parameter of the node (perspectivenet_ros/params.py)"
    elif kind == "ros2":
        declared = launch_arguments(args[0]) if args else None
        if declared is None:
            problem = f"no launch file launch/{args[0] if args else ''}"
        else:
            unknown = [a.split(":=")[0] for a in args[1:] if ":=" in a and a.split(":=")[0] not in declared]
            problem = f"launch argument(s) {', '.join(unknown)} not declared" if unknown else None
    elif kind == "file" and not (REPO / what).is_file():
        problem = f"no file {what}"
    elif what.endswith(("detector_node:main", "lifecycle_node:main")):
        problem = _ros_args_problem(Path(command.argv[0]).name, args)
    else:
        problem = _parse_problem(program_parser(kind, what), args, command.inline)
    return None if problem is None else f"{command.where()}: `{shlex.join(command.argv)}`: {problem}"


# --- links -----------------------------------------------------------------------------------------

def slug(heading: str) -> str:
    """The anchor GitHub gives a heading: lower case, punctuation dropped, spaces → hyphens."""
    text = re.sub(r"[^\w\- ]", "", heading.strip().lower().replace("`", ""))
    return text.replace(" ", "-")


def anchors(path: Path) -> set[str]:
    text = FENCE.sub("", path.read_text())
    return {slug(m.group(1)) for m in re.finditer(r"^#{1,6}\s+(.+?)\s*#*$", text, re.M)}


def link_problems(path: Path, text: str | None = None) -> list[str]:
    """Relative links and images of a Markdown file that do not resolve (file, or #anchor in it)."""
    text = path.read_text() if text is None else text
    prose = INLINE.sub("", FENCE.sub(lambda m: "\n" * m.group(0).count("\n"), text))
    problems = []
    for match in LINK.finditer(prose):
        target = match.group(1)
        if re.match(r"[a-z][a-z0-9+.-]*:", target):  # http:, https:, mailto:
            continue
        file_part, _, anchor = target.partition("#")
        resolved = (path.parent / file_part).resolve() if file_part else path
        line = prose.count("\n", 0, match.start()) + 1
        if not resolved.exists():
            problems.append(f"{path}:{line}: link to {target}: no file {resolved}")
        elif anchor and resolved.suffix == ".md" and anchor not in anchors(resolved):
            problems.append(f"{path}:{line}: link to {target}: no heading #{anchor} in {resolved.name}")
    return problems
