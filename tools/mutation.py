"""Mutation testing of rotflow's core modules: an AST mutator and a fork-per-mutant runner.

Each mutant changes one thing in one module (an operator, a comparison, a constant, a boolean, a
``not``, a returned value, a statement, a keyword argument, a slice bound); the module's test
selection is run against it, and a mutant the tests still pass is a *survivor*.

Usage (from the repository root)::

    python tools/mutation.py                                   # the default modules, at HEAD
    python tools/mutation.py src/rotflow/so2.py src/rotflow/so3.py --rev HEAD~2
    python tools/mutation.py "src/rotflow/align.py::tests/test_align_keys_correspondence.py -k aligned"
    python tools/mutation.py --list src/rotflow/so2.py         # the mutants, not run
    python tools/mutation.py --json out.json ...               # every mutant and its outcome
    python tools/mutation.py --rerun out.json --json after.json   # only the survivors of out.json
    python tools/mutation.py --kernels numba --sample 20 src/rotflow/_kernels/helix.py
    python tools/mutation.py --package stats warp --package-sample 120 --json out.json   # score per package

A module argument is ``PATH`` (its tests are looked up in :data:`DEFAULT_TESTS` by the end of the
path) or ``PATH::PYTEST ARGUMENTS`` (shell-split; the module's own file is added for its doctests).
``--sample N`` keeps N mutants per module, drawn uniformly with ``--seed`` (default 0);
``--package-sample N`` keeps N per package, shared among its modules in proportion to their mutants.
``--package NAME`` runs every module of a package from :data:`DEFAULT_TESTS`; the run ends with the
score per package (also under ``"packages"`` in the ``--json`` file).

How it runs, and why it never touches the working tree: the sources (``src/``, ``tests/``,
``pyproject.toml``) of ``--rev`` (default HEAD; ``--working-tree`` copies the files as they are
instead) are extracted into a temporary directory; each mutant is written into that copy, tested
with ``PYTHONPATH=<copy>/src`` and restored. With ``--kernels numpy`` (the default, setting
``ROTFLOW_KERNELS=numpy``) the runner imports the test run's third-party modules once and forks one
child per mutant, which imports rotflow afresh and runs ``pytest -x -q -p no:cacheprovider -n 0
--hypothesis-seed=0`` on the selection; this saves the 1-4 s of imports per mutant. With
``--kernels numba`` every mutant runs in a fresh interpreter with its own empty numba cache (a
forked numba is not safe, and a cache keyed on the file's mtime could serve a stale compile), so
each costs a full compile: sample. A mutant is *killed* when the run fails, errors, or exceeds its
timeout (3x the unmutated run plus 10 s). A baseline run, traced with ``sys.settrace``, first
checks that the selection passes unmutated and records which lines it executes: mutants on lines
it never executes are reported as *uncovered* survivors without being run (under numpy these
include the numba-only code, which is ``--kernels numba``'s business).

Why not mutmut or cosmic-ray: mutmut 3 runs mutants through trampolines in the module and forks
inside one process, which breaks numba-compiled functions (the kernels) and anything that imports
them; cosmic-ray needs a session database and a config per module and restarts the interpreter per
mutant (the imports then dominate). The operator set needed here is small, and a script that knows
the project's test layout can pick a fast test selection per module and re-run only the survivors.

Operators: ``+ -`` / ``* /`` / ``// %`` / ``** @`` / ``& | ^`` swaps (also in ``+=`` etc.);
``< <=``, ``> >=``, ``< >``, ``<= >=``, ``== !=``, ``is``/``is not``, ``in``/``not in``; ``and`` /
``or``; ``not x`` -> ``x``, ``-x`` -> ``x``, ``~x`` -> ``x``; integer ``c`` -> ``c + 1``, ``c - 1``;
float ``c`` -> ``c + 1``, ``0`` (or 1 when ``c == 0``); ``True`` / ``False``; ``return x`` ->
``return None``; dropping an expression statement, a ``raise``, an augmented assignment, an
assignment to a subscript or attribute, or a re-assignment of a name already bound in the
function; dropping one keyword argument; dropping a slice bound. Docstrings, other strings,
annotations and ``__all__`` are not mutated.
"""

from __future__ import annotations

import argparse
import ast
import copy
import importlib.util
import json
import os
import random
import shlex
import shutil
import signal
import subprocess
import sys
import tempfile
import time
from dataclasses import asdict, dataclass, field
from pathlib import Path

#: Test selection per module (matched on the end of the module's path), fastest first: with ``-x``
#: a killed mutant stops at its first failure, a survivor runs everything. Every module of
#: src/rotflow has one; ``--package`` picks a package's modules from this table.
DEFAULT_TESTS = {
    # the method, at the root
    "rotflow/so2.py": "tests/test_so2_so3.py tests/test_mutation_kills.py tests/test_flow_contract.py",
    "rotflow/so3.py": "tests/test_so2_so3.py tests/test_mutation_kills.py tests/test_flow_contract.py",
    "rotflow/se.py": "tests/test_stats_poses.py tests/test_stats_values.py tests/test_warp_values.py tests/test_warp_field.py",
    "rotflow/flow.py": "tests/test_flow_contract.py tests/test_mutation_kills.py tests/test_flow_2d.py",
    "rotflow/limits.py": "tests/test_limits.py",
    "rotflow/errors.py": "tests/test_cli_examples.py",
    "rotflow/_kernels/__init__.py": "tests/test_kernels.py",
    "rotflow/_kernels/backend.py": "tests/test_kernels.py tests/test_core_hostile.py",
    "rotflow/_kernels/fit.py": "tests/test_kernels.py tests/test_frames.py",
    "rotflow/_kernels/mesh.py": "tests/test_kernels.py tests/test_frames.py",
    "rotflow/_kernels/se.py": "tests/test_stats_poses.py tests/test_stats_kernels.py tests/test_stats_values.py",
    "rotflow/_kernels/warp.py": "tests/test_warp_resample.py tests/test_warp_field.py",
    "rotflow/collisions/__init__.py": "tests/test_collisions_guarantee.py",
    "rotflow/_kernels/logarithm.py": "tests/test_so2_so3.py tests/test_flow_contract.py tests/test_mutation_kills.py tests/test_kernels.py",
    "rotflow/_kernels/helix.py": "tests/test_flow_contract.py tests/test_mutation_kills.py tests/test_kernels.py tests/test_flow_2d.py",
    "rotflow/_times.py": "tests/test_mutation_kills.py tests/test_flow_contract.py tests/test_kernels.py",
    "rotflow/turning.py": "tests/test_flow_contract.py tests/test_mutation_kills.py tests/test_flow_2d.py -k 'turn or half or contract or kill'",
    "rotflow/align.py": "tests/test_align_keys_correspondence.py tests/test_flow_contract.py tests/test_mutation_kills.py",
    "rotflow/keyframes.py": "tests/test_align_keys_correspondence.py tests/test_flow_contract.py tests/test_mutation_kills.py",
    "rotflow/metrics.py": "tests/test_metrics.py tests/test_flow_contract.py tests/test_mutation_kills.py",
    "rotflow/correspondence.py": "tests/test_align_keys_correspondence.py tests/test_mutation_kills.py",
    "rotflow/fit.py": "tests/test_frames.py tests/test_metrics.py tests/test_flow_2d.py",
    "rotflow/frames.py": "tests/test_frames.py tests/test_smoothing.py tests/test_flow_contract.py",
    "rotflow/neighbours.py": "tests/test_smoothing.py tests/test_kernels.py tests/test_flow_2d.py",
    "rotflow/interpolate.py": "tests/test_flow_contract.py tests/test_frames.py tests/test_flow_3d.py",
    "rotflow/protocol.py": "tests/test_flow_contract.py tests/test_core_hostile.py",
    "rotflow/shapes.py": "tests/test_bad_input.py tests/test_flow_3d.py tests/test_flow_2d.py",
    "rotflow/examples.py": "tests/test_cli.py -k demo",
    "rotflow/_checks.py": "tests/test_mutation_kills.py tests/test_bad_input.py tests/test_core_hostile.py",
    "rotflow/tolerances.py": "tests/test_flow_contract.py tests/test_frames.py tests/test_stats_values.py",
    "rotflow/notes.py": "tests/test_layers.py tests/test_cli_grammar.py",
    "rotflow/_optional.py": "tests/test_layers.py tests/test_minimal_install.py",
    "rotflow/_process.py": "tests/test_hostile_outputs.py tests/test_check_hostile.py",
    "rotflow/__init__.py": "tests/test_startup.py tests/test_layers.py",
    "rotflow/__main__.py": "tests/test_startup.py",
    # the libraries
    "rotflow/medial/__init__.py": "tests/test_medial.py",
    "rotflow/medial/flow.py": "tests/test_flow_contract.py tests/test_mutation_kills.py tests/test_medial.py",
    "rotflow/io/formats.py": "tests/test_io_formats.py tests/test_io.py tests/test_io_module_examples.py -k 'not docs_list'",  # docs/ is not in the copy
    "rotflow/io/__init__.py": "tests/test_io.py tests/test_io_formats.py tests/test_io_module_examples.py -k 'not docs_list'",
    "rotflow/io/shape.py": "tests/test_io.py tests/test_io_formats.py tests/test_io_module_examples.py -k 'not docs_list'",
    "rotflow/io/medial.py": "tests/test_io_module_examples.py tests/test_medial_io.py tests/test_io_formats.py -k 'not docs_list'",
    # the caudate tests (minutes each under numpy kernels) stay in the suite; the small shapes of
    # test_collisions_paths.py drive the same repair and detector paths
    "rotflow/_kernels/collide.py": "tests/test_collisions_guarantee.py tests/test_collisions_paths.py tests/test_collisions.py -k 'not caudates'",
    "rotflow/collisions/detect.py": "tests/test_collisions_guarantee.py tests/test_collisions_paths.py tests/test_collisions.py -k 'not caudates'",
    "rotflow/collisions/bounds.py": "tests/test_collisions_guarantee.py tests/test_collisions_paths.py tests/test_collisions.py -k 'not caudates'",
    "rotflow/collisions/trajectory.py": "tests/test_collisions_guarantee.py tests/test_collisions_paths.py tests/test_collisions.py -k 'not caudates'",
    "rotflow/collisions/repair.py": "tests/test_collisions_guarantee.py tests/test_collisions_paths.py tests/test_collisions.py -k 'not caudates'",
    "rotflow/medial/boundary.py": "tests/test_medial.py tests/test_medial_pvd_spokes.py",
    "rotflow/medial/frames.py": "tests/test_medial.py tests/test_medial_symmetry.py tests/test_stats_medial.py",
    "rotflow/medial/model.py": "tests/test_medial.py tests/test_medial_io.py",
    "rotflow/medial/resample.py": "tests/test_medial_symmetry.py tests/test_srep_lattice_json.py",
    "rotflow/medial/symmetry.py": "tests/test_medial_symmetry.py",
    "rotflow/medial/synthetic.py": "tests/test_medial.py tests/test_stats_medial.py",
    "rotflow/stats/__init__.py": "tests/test_stats_values.py",
    "rotflow/stats/distance.py": "tests/test_stats_values.py tests/test_stats_shapes.py",
    "rotflow/stats/medial.py": "tests/test_stats_values.py tests/test_stats_medial.py",
    "rotflow/stats/medial_twists.py": "tests/test_stats_values.py tests/test_stats_medial.py",
    "rotflow/stats/modes.py": "tests/test_stats_values.py tests/test_stats_shapes.py tests/test_stats_spread.py",
    "rotflow/stats/poses.py": "tests/test_stats_values.py tests/test_stats_poses.py tests/test_stats_kernels.py",
    "rotflow/stats/procrustes.py": "tests/test_stats_values.py tests/test_stats_shapes.py",
    "rotflow/stats/shapes.py": "tests/test_stats_values.py tests/test_stats_shapes.py tests/test_stats_spread.py",
    "rotflow/warp/__init__.py": "tests/test_warp_values.py",
    "rotflow/warp/field.py": "tests/test_warp_values.py tests/test_warp_field.py",
    "rotflow/warp/grid.py": "tests/test_warp_values.py tests/test_warp_resample.py -k 'not whole_warp and not numba_and_numpy'",
    "rotflow/warp/resample.py": "tests/test_warp_values.py tests/test_warp_resample.py -k 'not whole_warp and not numba_and_numpy'",
    "rotflow/warp/svf.py": "tests/test_warp_values.py tests/test_warp_field.py -k 'not folds_no_voxel'",
    "rotflow/warp/voxelise.py": "tests/test_warp_values.py tests/test_warp_voxelise.py",
    # files
    "rotflow/io/_quiet.py": "tests/test_io.py",
    "rotflow/io/arrays.py": "tests/test_limits.py tests/test_io.py",
    "rotflow/io/atomic.py": "tests/test_atomic.py tests/test_hostile_outputs.py tests/test_cohort_companions.py",
    "rotflow/io/freesurfer.py": "tests/test_io_gifti_freesurfer.py",
    "rotflow/io/gifti.py": "tests/test_io_gifti_freesurfer.py tests/test_limits.py",
    "rotflow/io/limits.py": "tests/test_limits.py tests/test_safety.py",
    "rotflow/io/m3d.py": "tests/test_medial_io.py tests/test_srep_consumers.py",
    "rotflow/io/meshfiles.py": "tests/test_io.py tests/test_limits.py tests/test_provenance.py -k 'not batch'",
    "rotflow/io/nifti.py": "tests/test_io_nifti.py",
    "rotflow/io/provenance.py": "tests/test_provenance.py -k 'not batch'",  # a dask cluster does not start in the runner's forked child
    "rotflow/io/series.py": "tests/test_series_point_data.py tests/test_series_writers.py tests/test_velocities.py tests/test_cli_encoding.py",
    "rotflow/io/space.py": "tests/test_space.py -k 'not batch'",  # a dask cluster does not start in the runner's forked child
    "rotflow/io/srep_common.py": "tests/test_srep_lattice_json.py tests/test_srep_consumers.py",
    "rotflow/io/srep_json.py": "tests/test_srep_lattice_json.py tests/test_medial_io.py",
    "rotflow/io/srep_legacy.py": "tests/test_srep_consumers.py tests/test_medial_io.py",
    "rotflow/io/srep_shanapy.py": "tests/test_srep_consumers.py",
    "rotflow/io/vtk.py": "tests/test_vtk_legacy_form.py tests/test_series_point_data.py tests/test_io.py tests/test_limits.py",
    # pictures
    "rotflow/plot/__init__.py": "tests/test_pictures.py",
    "rotflow/plot/drawing.py": "tests/test_pictures.py",
    "rotflow/plot/figures.py": "tests/test_pictures.py",
    "rotflow/plot/slices.py": "tests/test_pictures.py",
    "rotflow/plot/medial.py": "tests/test_cli_medial.py tests/test_pictures.py",
    "rotflow/plot/viewer.py": "tests/test_viewer_browser.py tests/test_pictures.py",
    # the application
    "rotflow/cli/__init__.py": "tests/test_startup.py tests/test_cli_grammar.py",
    "rotflow/cli/main.py": "tests/test_cli_grammar.py tests/test_cli.py",
    "rotflow/cli/pair.py": "tests/test_cli.py tests/test_io.py",
    "rotflow/cli/stages.py": "tests/test_cli_verbose.py",
    "rotflow/cli/progress.py": "tests/test_cli_verbose.py",
    "rotflow/cli/outputs.py": "tests/test_cli_examples.py tests/test_cli.py tests/test_cli_medial.py",
    "rotflow/cli/demo.py": "tests/test_cli.py -k demo",
    "rotflow/cli/batch.py": "tests/test_batch_record.py tests/test_batch.py",
    "rotflow/cli/cohort.py": "tests/test_cli_cohort.py tests/test_cohort_companions.py",
    "rotflow/cli/warp.py": "tests/test_cli_warp.py",
    "rotflow/cli/reproduce/__init__.py": "tests/test_paper.py",
    "rotflow/cli/reproduce/claims.py": "tests/test_paper.py",
    "rotflow/cli/reproduce/frame_choice.py": "tests/test_frame_choice.py",
    "rotflow/cli/reproduce/measures.py": "tests/test_paper.py",
    "rotflow/cli/reproduce/paper.py": "tests/test_paper.py",
    "rotflow/cli/reproduce/report.py": "tests/test_paper.py",
}
#: The core (kernels.py, the module before the refactor into _kernels/, stays in the table for runs
#: at older revisions).
CORE = ["so2", "so3", "flow", "_kernels/logarithm", "_kernels/helix", "_times", "turning", "align", "keyframes", "metrics",
        "medial/flow"]
DEFAULT_MODULES = ["src/rotflow/" + m + ".py" for m in CORE]


def package_of(module: str) -> str:
    """The package a module path belongs to: its folder under rotflow/ (``root`` for the top level)."""
    parts = module.split("rotflow/", 1)[-1].split("/")
    return parts[0] if len(parts) > 1 else "root"


def package_modules(name: str) -> list[str]:
    """The modules of package ``name`` (``root`` for the top level) that the table has."""
    return ["src/" + k for k in DEFAULT_TESTS if package_of(k) == name]


#: Tests that only make sense with numba in use, deselected under ``--kernels numpy``.
NUMBA_ONLY = [
    "tests/test_kernels.py::test_kernels_in_use",
    "tests/test_kernels.py::test_fused_kernels_equal_the_numpy_reference_for_every_option",
    "tests/test_frames.py::test_fused_horn_equals_the_numpy_reference",
    "tests/test_stats_kernels.py::test_the_fused_barycentre_equals_the_numpy_reference",
]
PYTEST_FLAGS = ["-x", "-q", "-p", "no:cacheprovider", "-n", "0", "--hypothesis-seed=0", "--no-header"]  # -n 0: one process per mutant, not the suite's workers


# -- mutants ------------------------------------------------------------------------------------
@dataclass
class Mutant:
    module: str  # path relative to the copy's root
    line: int
    end_line: int
    col: int
    op: str
    before: str  # the source text replaced
    after: str  # its replacement
    source: str = field(repr=False, default="")
    outcome: str = ""  # killed / timeout / error / survived / uncovered
    seconds: float = 0.0
    key: str = ""  # (module, op, before, after, occurrence): stable under edits elsewhere
    id: str = ""


_BINOPS = {
    ast.Add: [ast.Sub], ast.Sub: [ast.Add], ast.Mult: [ast.Div], ast.Div: [ast.Mult],
    ast.FloorDiv: [ast.Div], ast.Mod: [ast.FloorDiv], ast.Pow: [ast.Mult], ast.MatMult: [ast.Mult],
    ast.BitAnd: [ast.BitOr], ast.BitOr: [ast.BitAnd], ast.BitXor: [ast.BitOr],
}
_CMPOPS = {
    ast.Lt: [ast.LtE, ast.Gt], ast.LtE: [ast.Lt, ast.GtE], ast.Gt: [ast.GtE, ast.Lt], ast.GtE: [ast.Gt, ast.LtE],
    ast.Eq: [ast.NotEq], ast.NotEq: [ast.Eq], ast.Is: [ast.IsNot], ast.IsNot: [ast.Is],
    ast.In: [ast.NotIn], ast.NotIn: [ast.In],
}


def _segment(lines: list[bytes], node) -> bytes:
    """The node's source text (ast offsets are UTF-8 byte offsets)."""
    if node.lineno == node.end_lineno:
        return lines[node.lineno - 1][node.col_offset:node.end_col_offset]
    parts = [lines[node.lineno - 1][node.col_offset:]] + lines[node.lineno:node.end_lineno - 1]
    return b"".join(parts + [lines[node.end_lineno - 1][:node.end_col_offset]])


def _splice(lines: list[bytes], node, text: str) -> str:
    """The module's source with the node's text replaced by ``text``, keeping the line count."""
    head = b"".join(lines[:node.lineno - 1]) + lines[node.lineno - 1][:node.col_offset]
    tail = lines[node.end_lineno - 1][node.end_col_offset:] + b"".join(lines[node.end_lineno:])
    missing = node.end_lineno - node.lineno - text.count("\n")
    if missing > 0:  # a multi-line node replaced by one line: the newlines go after its last line
        nl = tail.find(b"\n")
        tail = tail + b"\n" * missing if nl < 0 else tail[:nl] + b"\n" * missing + tail[nl:]
    return (head + text.encode() + tail).decode()


class _Collector(ast.NodeVisitor):
    def __init__(self, module: str, src: str):
        self.module = module
        self.src = src
        self.lines = src.encode().splitlines(keepends=True)
        self.mutants: list[Mutant] = []
        self.skip: set[int] = set()  # ids of nodes never to mutate (docstrings, annotations, __all__)
        self.bound: list[set[str]] = [set()]

    # helpers
    def _add(self, node, replacement_node, op: str, stmt: bool = False) -> None:
        before = _segment(self.lines, node).decode()
        after = "pass" if replacement_node is None else ast.unparse(replacement_node)
        if not stmt and replacement_node is not None:
            if ast.unparse(node) == after:
                return
            after = after if isinstance(node, (ast.stmt, ast.Slice)) else f"({after})"
        new = _splice(self.lines, node, after)
        try:
            compile(new, self.module, "exec")
        except SyntaxError:
            return
        self.mutants.append(Mutant(self.module, node.lineno, node.end_lineno, node.col_offset, op, before, after, new))

    def _replace_child(self, node, attr, value, op, index=None):
        new = copy.deepcopy(node)
        if index is None:
            setattr(new, attr, value)
        else:
            getattr(new, attr)[index] = value
        self._add(node, new, op)

    # docstrings, annotations, __all__
    def _mark_skip(self, node) -> None:
        for sub in ast.walk(node):
            self.skip.add(id(sub))

    def _body_docstring(self, body) -> None:
        if body and isinstance(body[0], ast.Expr) and isinstance(body[0].value, ast.Constant) and isinstance(body[0].value.value, str):
            self._mark_skip(body[0])

    def visit_Module(self, node):
        self._body_docstring(node.body)
        self.generic_visit(node)

    def visit_ClassDef(self, node):
        self._body_docstring(node.body)
        for d in node.decorator_list:
            self._mark_skip(d)
        self.generic_visit(node)

    def visit_FunctionDef(self, node):
        self._body_docstring(node.body)
        for d in node.decorator_list:
            self._mark_skip(d)
        if node.returns is not None:
            self._mark_skip(node.returns)
        for a in ast.walk(node.args):
            if isinstance(a, ast.arg) and a.annotation is not None:
                self._mark_skip(a.annotation)
        params = {a.arg for a in node.args.args + node.args.kwonlyargs + node.args.posonlyargs}
        self.bound.append(params)
        self.generic_visit(node)
        self.bound.pop()

    visit_AsyncFunctionDef = visit_FunctionDef

    def visit_AnnAssign(self, node):
        self._mark_skip(node.annotation)
        self.generic_visit(node)

    def visit_JoinedStr(self, node):  # messages
        self._mark_skip(node)

    def visit_Assign(self, node):
        if any(isinstance(t, ast.Name) and t.id == "__all__" for t in node.targets):
            self._mark_skip(node)
            return
        if id(node) not in self.skip:
            names = [t.id for t in node.targets if isinstance(t, ast.Name)]
            if any(isinstance(t, (ast.Subscript, ast.Attribute)) for t in node.targets) or (
                names and all(n in self.bound[-1] for n in names)
            ):
                self._add(node, None, "drop-statement", stmt=True)
            for t in node.targets:
                for sub in ast.walk(t):
                    if isinstance(sub, ast.Name):
                        self.bound[-1].add(sub.id)
        self.generic_visit(node)

    def visit_AugAssign(self, node):
        if id(node) not in self.skip:
            self._add(node, None, "drop-statement", stmt=True)
            for alt in _BINOPS.get(type(node.op), []):
                new = copy.deepcopy(node)
                new.op = alt()
                self._add(node, new, "augassign-op", stmt=True)
        self.generic_visit(node)

    def visit_Expr(self, node):
        if id(node) not in self.skip and isinstance(node.value, ast.Call):
            self._add(node, None, "drop-statement", stmt=True)
        self.generic_visit(node)

    def visit_Raise(self, node):
        if id(node) not in self.skip:
            self._add(node, None, "drop-raise", stmt=True)
        self._mark_skip(node)  # not the message

    def visit_Return(self, node):
        if id(node) not in self.skip and node.value is not None and not (
            isinstance(node.value, ast.Constant) and node.value.value is None
        ):
            self._add(node, ast.Return(value=ast.Constant(None)), "return-none", stmt=True)
        self.generic_visit(node)

    def visit_BinOp(self, node):
        if id(node) not in self.skip:
            for alt in _BINOPS.get(type(node.op), []):
                self._replace_child(node, "op", alt(), "binop")
        self.generic_visit(node)

    def visit_Compare(self, node):
        if id(node) not in self.skip:
            for i, o in enumerate(node.ops):
                for alt in _CMPOPS.get(type(o), []):
                    self._replace_child(node, "ops", alt(), "compare", index=i)
        self.generic_visit(node)

    def visit_BoolOp(self, node):
        if id(node) not in self.skip:
            self._replace_child(node, "op", ast.Or() if isinstance(node.op, ast.And) else ast.And(), "boolop")
        self.generic_visit(node)

    def visit_UnaryOp(self, node):
        if id(node) not in self.skip and isinstance(node.op, (ast.Not, ast.USub, ast.Invert)):
            self._add(node, node.operand, "unary-drop")
        self.generic_visit(node)

    def visit_Constant(self, node):
        if id(node) in self.skip:
            return
        v = node.value
        if isinstance(v, bool):
            self._add(node, ast.Constant(not v), "constant")
        elif isinstance(v, int):
            self._add(node, ast.Constant(v + 1), "constant")
            self._add(node, ast.Constant(v - 1), "constant")
        elif isinstance(v, float):
            self._add(node, ast.Constant(v + 1.0), "constant")
            self._add(node, ast.Constant(0.0 if v != 0 else 1.0), "constant")

    def visit_Call(self, node):
        if id(node) not in self.skip:
            for i, kw in enumerate(node.keywords):
                if kw.arg is None:
                    continue
                new = copy.deepcopy(node)
                del new.keywords[i]
                self._add(node, new, "drop-keyword")
        self.generic_visit(node)

    def visit_Slice(self, node):
        if id(node) not in self.skip:
            for attr in ("lower", "upper", "step"):
                if getattr(node, attr) is not None:
                    new = copy.deepcopy(node)
                    setattr(new, attr, None)
                    self._add(node, new, "slice-bound")
        self.generic_visit(node)

    def generic_visit(self, node):
        for child in ast.iter_child_nodes(node):
            if isinstance(child, ast.Constant) and id(child) in self.skip:
                continue
            self.visit(child)


def collect(root: Path, module: str) -> list[Mutant]:
    src = (root / module).read_text()
    c = _Collector(module, src)
    c.visit(ast.parse(src))
    seen: dict[tuple, int] = {}
    for m in c.mutants:
        k = (m.module, m.op, m.before.strip(), m.after)
        seen[k] = seen.get(k, 0) + 1
        m.key = json.dumps(list(k) + [seen[k]])
        m.id = f"{m.module}:{m.line}:{m.col}:{m.op}"
    return c.mutants


# -- running ------------------------------------------------------------------------------------
def _make_copy(repo: Path, rev: str | None, dest: Path) -> str:
    items = ["src", "tests", "pyproject.toml"]
    if rev is None:
        for it in items:
            s = repo / it
            if s.is_dir():
                shutil.copytree(s, dest / it, ignore=shutil.ignore_patterns("__pycache__", "*.pyc", ".hypothesis"))
            else:
                shutil.copy2(s, dest / it)
        return "working tree (" + subprocess.run(["git", "rev-parse", "--short", "HEAD"], cwd=repo, capture_output=True, text=True).stdout.strip() + " + edits)"
    sha = subprocess.run(["git", "rev-parse", rev], cwd=repo, capture_output=True, text=True, check=True).stdout.strip()
    archive = subprocess.run(["git", "archive", sha, *items], cwd=repo, capture_output=True, check=True).stdout
    subprocess.run(["tar", "-x", "-C", str(dest)], input=archive, check=True)
    return sha


def _tracer_for(path: str, hits: set[int]):
    target = os.path.realpath(path)
    known: dict[str, bool] = {}

    def local(frame, event, arg):
        if event == "line":
            hits.add(frame.f_lineno)
        return local

    def glob(frame, event, arg):
        name = frame.f_code.co_filename
        ours = known.get(name)
        if ours is None:
            ours = known[name] = os.path.realpath(name) == target
        if ours:
            hits.add(frame.f_lineno)
            return local
        return None

    return glob


def _child_pytest(args: list[str], log: Path, trace_path: str | None = None, report_fd: int | None = None) -> None:
    """Body of a forked child: run pytest, report, and _exit (never return into the parent's code)."""
    code = 3
    try:
        os.setpgid(0, 0)
        fd = os.open(log, os.O_WRONLY | os.O_CREAT | os.O_TRUNC)
        os.dup2(fd, 1)
        os.dup2(fd, 2)
        import pytest

        hits: set[int] = set()
        if trace_path is not None:
            import threading

            sys.settrace(_tracer_for(trace_path, hits))
            threading.settrace(_tracer_for(trace_path, hits))
        code = int(pytest.main(args))
        sys.settrace(None)
        if report_fd is not None:
            mods = sorted({n.split(".")[0] for n, m in list(sys.modules.items()) if m is not None})
            os.write(report_fd, json.dumps({"hits": sorted(hits), "modules": mods}).encode())
            os.close(report_fd)
        sys.stdout.flush()
        sys.stderr.flush()
    except BaseException:  # noqa: BLE001 - a child must always _exit
        import traceback

        traceback.print_exc()
    finally:
        os._exit(code)


def _wait(pid: int, timeout: float) -> tuple[int | None, float]:
    t0 = time.monotonic()
    while True:
        done, status = os.waitpid(pid, os.WNOHANG)
        if done:
            return os.waitstatus_to_exitcode(status), time.monotonic() - t0
        if time.monotonic() - t0 > timeout:
            try:
                os.killpg(pid, signal.SIGKILL)
            except ProcessLookupError:
                pass
            os.waitpid(pid, 0)
            return None, time.monotonic() - t0
        time.sleep(0.02)


class Runner:
    def __init__(self, root: Path, kernels: str, fresh: bool):
        self.root = root
        self.kernels = kernels
        self.fresh = fresh or kernels == "numba"
        self.log = root / "mutant.log"
        self.preloaded = False

    def run(self, args: list[str], timeout: float, trace: str | None = None, own_cache: bool = True) -> tuple[int | None, float, dict]:
        if self.fresh:
            env = dict(os.environ)
            # a mutated kernels module gets an empty numba cache (a cache keyed on the file's mtime
            # and size could serve the unmutated compile); other modules share one, so the
            # unmutated kernels are compiled once
            cache = tempfile.mkdtemp(prefix="numba-cache-") if own_cache else str(self.root / ".numba-cache")
            env["NUMBA_CACHE_DIR"] = cache
            t0 = time.monotonic()
            with open(self.log, "w") as log:
                p = subprocess.Popen([sys.executable, "-m", "pytest", *args], cwd=self.root, env=env, stdout=log,
                                     stderr=subprocess.STDOUT, start_new_session=True)
                try:
                    code = p.wait(timeout)
                except subprocess.TimeoutExpired:
                    os.killpg(p.pid, signal.SIGKILL)
                    p.wait()
                    code = None
            if own_cache:
                shutil.rmtree(cache, ignore_errors=True)
            return code, time.monotonic() - t0, {}
        r, w = os.pipe() if trace is not None else (None, None)
        pid = os.fork()
        if pid == 0:
            if r is not None:
                os.close(r)
            _child_pytest(args, self.log, trace, w)
        report = {}
        if w is not None:
            os.close(w)
            chunks = []
            code, secs = None, 0.0
            t0 = time.monotonic()
            os.set_blocking(r, False)
            while True:  # read while waiting: a big report would otherwise block the child
                try:
                    b = os.read(r, 1 << 16)
                    if b:
                        chunks.append(b)
                        continue
                    if b == b"":
                        break
                except BlockingIOError:
                    pass
                if time.monotonic() - t0 > timeout:
                    break
                time.sleep(0.02)
            os.close(r)
            code, secs = _wait(pid, max(1.0, timeout - (time.monotonic() - t0)))
            secs = time.monotonic() - t0
            if chunks:
                report = json.loads(b"".join(chunks))
            return code, secs, report
        code, secs = _wait(pid, timeout)
        return code, secs, report

    def preload(self, modules: list[str]) -> None:
        """Import the test run's third-party modules in this (parent) process, once."""
        if self.preloaded or self.fresh:
            return
        import importlib.util

        skip = {"rotflow", "conftest", "tests", "__main__", "numba", "llvmlite"}
        for name in modules:
            if name in skip or name.startswith("test_") or name in sys.modules:
                continue
            try:
                spec = importlib.util.find_spec(name)
                origin = os.path.realpath(spec.origin or "") if spec is not None else ""
                if spec is None or origin.startswith(os.path.realpath(self.root)):
                    continue  # the copy's own modules are imported afresh by each mutant
                __import__(name)
            except BaseException:  # noqa: BLE001 - best effort
                continue
        self.preloaded = True


def _outcome(code: int | None) -> str:
    if code is None:
        return "timeout"
    if code == 0:
        return "survived"
    if code == 1:
        return "killed"
    return "error"


def _quotas(root: Path, specs: list, n: int) -> dict[str, int]:
    """Mutants per module for ``--package-sample n``: each package's n shared in proportion to its modules' mutants."""
    counts = {path: len(collect(root, path)) for path, _ in specs if (root / path).exists()}
    out = {}
    for pkg in {package_of(p) for p in counts}:
        mods = [p for p in counts if package_of(p) == pkg]
        total = sum(counts[p] for p in mods)
        for p in mods:
            out[p] = max(1, round(n * counts[p] / total)) if total > n else counts[p]
    return out


def by_package(modules: dict) -> dict:
    """The modules' results summed per package (killed counts timeouts and errors too)."""
    out: dict[str, dict] = {}
    for path, v in modules.items():
        p = out.setdefault(package_of(path), {"total": 0, "of": 0, "killed": 0, "survived": 0, "uncovered": 0, "modules": 0, "seconds": 0.0})
        p["total"] += v["total"]
        p["of"] += v["of"]
        p["killed"] += v.get("killed", 0) + v.get("timeout", 0) + v.get("error", 0)
        p["survived"] += v.get("survived", 0)
        p["uncovered"] += v.get("uncovered", 0)
        p["modules"] += 1
        p["seconds"] += v["seconds"]
    for p in out.values():
        p["score"] = round(p["killed"] / p["total"], 4) if p["total"] else 1.0
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0], formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("modules", nargs="*", help="PATH or 'PATH::PYTEST ARGS' (default: the core modules)")
    ap.add_argument("--rev", default="HEAD", help="git revision to copy and mutate (default HEAD)")
    ap.add_argument("--working-tree", action="store_true", help="copy the working tree's files instead of --rev")
    ap.add_argument("--tests-rev", help="take tests/ from this revision instead (e.g. new tests against older code)")
    ap.add_argument("--tests-working-tree", action="store_true", help="take tests/ from the working tree")
    ap.add_argument("--add-tests", nargs="*", default=[], metavar="FILE",
                    help="copy these files (paths from the repository root) from the working tree into the copy")
    ap.add_argument("--kernels", choices=("numpy", "numba"), default="numpy")
    ap.add_argument("--fresh", action="store_true", help="a fresh interpreter per mutant (default under numba)")
    ap.add_argument("--sample", type=int, default=0, help="at most N mutants per module, uniformly drawn")
    ap.add_argument("--package", nargs="*", default=[], metavar="NAME",
                    help="every module of these packages (root, medial, collisions, stats, warp, _kernels, io, plot, cli)")
    ap.add_argument("--package-sample", type=int, default=0, metavar="N",
                    help="at most N mutants per package, shared among its modules in proportion to their mutants")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--only", nargs="*", default=None, help="only mutants whose id starts with one of these")
    ap.add_argument("--rerun", type=Path, help="only the survivors (and uncovered) of this earlier --json")
    ap.add_argument("--json", type=Path, help="write every mutant and its outcome here")
    ap.add_argument("--list", action="store_true", help="list the mutants, do not run them")
    ap.add_argument("--no-coverage", action="store_true", help="run mutants on lines the baseline never executes")
    ap.add_argument("--exclude-uncovered", action="store_true",
                    help="leave mutants on lines the baseline never executes out of the sample and the score "
                         "(for kernels.py under numpy: its numba-only code)")
    ns = ap.parse_args(argv)

    repo = Path(subprocess.run(["git", "rev-parse", "--show-toplevel"], capture_output=True, text=True, check=True).stdout.strip())
    specs = []
    chosen = list(ns.modules) + [m for p in ns.package for m in package_modules(p)]
    if ns.package and not chosen:
        ap.error(f"no modules in package(s) {ns.package}")
    for arg in chosen or DEFAULT_MODULES:
        path, _, tests = arg.partition("::")
        if not tests:
            match = [v for k, v in DEFAULT_TESTS.items() if path.endswith(k)]
            if not match:
                ap.error(f"{path}: no default test selection; give one as '{path}::tests/test_x.py ...'")
            tests = match[0]
        specs.append((path, shlex.split(tests)))

    previous = None
    if ns.rerun is not None:
        previous = {m["key"] for m in json.loads(ns.rerun.read_text())["mutants"] if m["outcome"] in ("survived", "uncovered")}

    os.environ.update({"ROTFLOW_KERNELS": ns.kernels if ns.kernels == "numpy" else "", "PYTHONDONTWRITEBYTECODE": "1",
                       "OPENBLAS_NUM_THREADS": "1", "OMP_NUM_THREADS": "1", "MKL_NUM_THREADS": "1"})
    if ns.kernels == "numba":
        os.environ.pop("ROTFLOW_KERNELS", None)
    sys.dont_write_bytecode = True
    tmp = Path(tempfile.mkdtemp(prefix="rotflow-mutation-"))
    root = tmp / "repo"
    root.mkdir()
    results = {"revision": None, "kernels": ns.kernels, "sample": ns.sample, "seed": ns.seed, "modules": {}, "mutants": []}
    try:
        results["revision"] = _make_copy(repo, None if ns.working_tree else ns.rev, root)
        if ns.tests_rev or ns.tests_working_tree:
            shutil.rmtree(root / "tests")
            t = tmp / "tests-source"
            t.mkdir()
            results["tests_revision"] = _make_copy(repo, None if ns.tests_working_tree else ns.tests_rev, t)
            shutil.move(str(t / "tests"), str(root / "tests"))
        for f in ns.add_tests:
            shutil.copy2(repo / f, root / f)
        if ns.add_tests:
            results["added_tests"] = ns.add_tests
        print(f"revision {results['revision']}, tests {results.get('tests_revision', 'same')}, kernels {ns.kernels}", flush=True)
        os.environ["PYTHONPATH"] = str(root / "src")
        sys.path.insert(0, str(root / "src"))
        os.chdir(root)
        runner = Runner(root, ns.kernels, ns.fresh)
        if (root / "tests" / "warm.py").exists() and importlib.util.find_spec("numba") and not ns.list:
            # the CLI's child processes (tests/safety.py) run numba kernels whatever --kernels says: fill the
            # copy's own kernel cache once, or their first compilations exceed the cases' wall-clock limits
            env = {k: v for k, v in os.environ.items() if k != "NUMBA_CACHE_DIR"}
            subprocess.run([sys.executable, "tests/warm.py", "all"], cwd=root, env={**env, "ROTFLOW_KERNELS": "numba"},
                           stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, timeout=900)
        quota = _quotas(root, specs, ns.package_sample) if ns.package_sample else {}
        for path, tests in specs:
            if not (root / path).exists():
                print(f"{path}: not in this revision, skipped", flush=True)
                continue
            mutants = collect(root, path)
            n_all = len(mutants)
            if previous is not None:
                mutants = [m for m in mutants if m.key in previous]
            if ns.only:
                mutants = [m for m in mutants if any(m.id.startswith(o) for o in ns.only)]
            if ns.list:
                for m in mutants:
                    print(f"{m.id}  {m.before.strip()[:60]!r} -> {m.after[:60]!r}")
                print(f"{path}: {len(mutants)} of {n_all} mutants")
                continue
            deselect = [a for t in NUMBA_ONLY for a in ("--deselect", t)] if ns.kernels == "numpy" else []
            # test files this revision does not have yet (or any more) are left out
            args = [a for a in PYTEST_FLAGS + deselect + tests + [path]
                    if not (a.split("::")[0].endswith(".py") and not (root / a.split("::")[0]).exists())]
            original = (root / path).read_text()
            trace = None if (ns.no_coverage or runner.fresh) else str((root / path).resolve())
            code, base_secs, report = runner.run(args, 900.0, trace, own_cache=False)
            if code != 0:
                print(f"{path}: the unmutated selection fails (exit {code}); see {runner.log}", flush=True)
                print(runner.log.read_text()[-3000:])
                return 2
            hits = set(report.get("hits", []))
            runner.preload(report.get("modules", []))
            covered = lambda m: trace is None or any(ln in hits for ln in range(m.line, m.end_line + 1))  # noqa: E731
            n_excluded = 0
            if ns.exclude_uncovered:
                n_excluded = sum(not covered(m) for m in mutants)
                mutants = [m for m in mutants if covered(m)]
            keep = min(k for k in (ns.sample, quota.get(path, 0)) if k) if (ns.sample or quota.get(path)) else 0
            if keep and len(mutants) > keep:
                mutants = sorted(random.Random(f"{ns.seed}:{path}").sample(mutants, keep), key=lambda m: (m.line, m.col))
            timeout = 3 * base_secs + 10
            print(f"{path}: {len(mutants)} mutants (of {n_all}, {n_excluded} uncovered left out); baseline {base_secs:.1f}s; tests: {' '.join(tests)}", flush=True)
            counts: dict[str, int] = {}
            t_mod = time.monotonic()
            for i, m in enumerate(mutants):
                if not covered(m):
                    m.outcome = "uncovered"
                else:
                    (root / path).write_text(m.source)
                    try:
                        code, m.seconds, _ = runner.run(args, timeout, own_cache="kernels" in path)
                    finally:
                        (root / path).write_text(original)
                    m.outcome = _outcome(code)
                counts[m.outcome] = counts.get(m.outcome, 0) + 1
                if m.outcome in ("survived",):
                    print(f"  SURVIVED {m.id}: {m.before.strip()[:70]!r} -> {m.after[:70]!r}", flush=True)
                if (i + 1) % 25 == 0:
                    print(f"  ... {i + 1}/{len(mutants)} ({time.monotonic() - t_mod:.0f}s) {counts}", flush=True)
            killed = sum(counts.get(k, 0) for k in ("killed", "timeout", "error"))
            total = len(mutants)
            score = killed / total if total else 1.0
            results["modules"][path] = {"total": total, "of": n_all, "excluded_uncovered": n_excluded, **counts, "score": round(score, 4),
                                        "seconds": round(time.monotonic() - t_mod, 1), "tests": tests}
            print(f"{path}: score {killed}/{total} = {score:.1%} {counts}", flush=True)
            results["mutants"].extend({k: v for k, v in asdict(m).items() if k != "source"} for m in mutants)
            if ns.json:  # after each module, so that a long run keeps what it has
                ns.json.write_text(json.dumps(results, indent=1))
        if not ns.list:
            results["packages"] = by_package(results["modules"])
            for name, v in results["packages"].items():
                print(f"package {name}: {v['killed']}/{v['total']} = {v['score']:.1%} (sampled {v['total']} of {v['of']} mutants, "
                      f"{v['modules']} modules, {v['seconds']:.0f}s)")
            tot = sum(v["total"] for v in results["modules"].values())
            kil = sum(v.get("killed", 0) + v.get("timeout", 0) + v.get("error", 0) for v in results["modules"].values())
            print(f"TOTAL: {kil}/{tot} = {kil / max(tot, 1):.1%}")
            if ns.json:
                ns.json.write_text(json.dumps(results, indent=1))
    finally:
        os.chdir(repo)
        shutil.rmtree(tmp, ignore_errors=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
