#!/usr/bin/env python3
"""Generate each package's parameter file and the docs' parameter and topic tables.

From the declarations the nodes themselves use -- ``PLANNER_PARAMETERS`` and ``BRIDGE_PARAMETERS``
(:class:`fivebfive_planner.ros.parameters.ParameterSpec` rows), ``PLANNER_TOPICS`` and
``BRIDGE_TOPICS`` (:class:`fivebfive_planner.ros.topic_specs.TopicSpec` rows) -- this writes:

* ``ros2_ws/src/<package>/config/<executable>.yaml``: every parameter at its default with a
  one-line comment, in the ROS 2 parameter-file format (installed to ``share/<package>/config/``);
* the blocks between ``<!-- BEGIN GENERATED <block> -->`` and ``<!-- END GENERATED <block> -->``
  in ``docs/planner.md`` and ``docs/bridge.md``.

``make reference`` (``python scripts/generate_reference.py``) rewrites what is stale;
``--check`` changes nothing and exits 1 naming every stale file
(``tests/system/test_reference.py``).
Whoever adds or changes a parameter or a topic runs ``make reference`` and commits the result.
"""

import argparse
import inspect
import math
import re
import sys
from dataclasses import dataclass
from pathlib import Path

from fivebfive_planner.node.planner_node import PlannerNode
from fivebfive_planner.node.settings import PLANNER_PARAMETERS
from fivebfive_planner.node.topics import PLANNER_TOPICS
from fivebfive_planner.ros.topic_specs import qos_summary
from fivebfive_sim_bridge.bridge_node import SimBridgeNode
from fivebfive_sim_bridge.bridge_settings import BRIDGE_PARAMETERS
from fivebfive_sim_bridge.bridge_topics import BRIDGE_TOPICS
from rcl_interfaces.msg import ParameterType

REPOSITORY = Path(__file__).resolve().parents[1]
COMMAND = 'make reference'


@dataclass(frozen=True)
class NodeReference:
    """One node's declarations and where they are rendered."""

    package: str
    executable: str
    node_class: type
    parameters: tuple
    parameters_source: str
    topics: tuple
    topics_source: str
    doc: str

    @property
    def node_name(self):
        """str: the node's default name (its constructor's ``node_name`` default)."""
        return inspect.signature(self.node_class).parameters['node_name'].default

    @property
    def config(self):
        """str: the parameter file, relative to the repository."""
        return f"ros2_ws/src/{self.package}/config/{self.executable}.yaml"


NODES = (
    NodeReference(
        'fivebfive_planner',
        'planner_node',
        PlannerNode,
        PLANNER_PARAMETERS,
        'fivebfive_planner.node.settings.PLANNER_PARAMETERS',
        PLANNER_TOPICS,
        'fivebfive_planner.node.topics.PLANNER_TOPICS',
        'docs/planner.md',
    ),
    NodeReference(
        'fivebfive_sim_bridge',
        'bridge_node',
        SimBridgeNode,
        BRIDGE_PARAMETERS,
        'fivebfive_sim_bridge.bridge_settings.BRIDGE_PARAMETERS',
        BRIDGE_TOPICS,
        'fivebfive_sim_bridge.bridge_topics.BRIDGE_TOPICS',
        'docs/bridge.md',
    ),
)


# -- values --------------------------------------------------------------------------------------
def yaml_float(value):
    """A double as YAML that rcl and YAML 1.1 readers both read as a double.

    ``.inf``, ``1.0``, ``1.0e-05``: the shortest exact decimal, with the point YAML 1.1 needs.
    """
    value = float(value)
    if math.isnan(value):
        return '.nan'
    if math.isinf(value):
        return '.inf' if value > 0 else '-.inf'
    mantissa, e, exponent = repr(value).partition('e')
    if '.' not in mantissa:
        mantissa += '.0'
    return f"{mantissa}{e}{exponent}"


def yaml_string(value):
    """A string as a single-quoted YAML scalar (so '353' or 'true' stay strings)."""
    return "'" + str(value).replace("'", "''") + "'"


def yaml_value(spec):
    """The default of ``spec`` as a YAML flow scalar or sequence of its declared type.

    Raises
    ------
    ValueError
        For an empty array (rcl cannot tell its type from the file) or an unknown type.
    """
    scalar = {
        ParameterType.PARAMETER_BOOL: lambda v: 'true' if v else 'false',
        ParameterType.PARAMETER_INTEGER: lambda v: str(int(v)),
        ParameterType.PARAMETER_DOUBLE: yaml_float,
        ParameterType.PARAMETER_STRING: yaml_string,
    }
    element = {
        ParameterType.PARAMETER_DOUBLE_ARRAY: yaml_float,
        ParameterType.PARAMETER_STRING_ARRAY: yaml_string,
        ParameterType.PARAMETER_INTEGER_ARRAY: lambda v: str(int(v)),
        ParameterType.PARAMETER_BOOL_ARRAY: scalar[ParameterType.PARAMETER_BOOL],
    }
    if spec.type in scalar:
        return scalar[spec.type](spec.default)
    if spec.type not in element:
        raise ValueError(f"parameter {spec.name!r}: no YAML form for type {spec.type}")
    if len(spec.default) == 0:
        raise ValueError(
            f"parameter {spec.name!r}: an empty array default cannot be written to a parameter "
            "file (rcl cannot tell its type)"
        )
    return '[' + ', '.join(element[spec.type](v) for v in spec.default) + ']'


def doc_float(value):
    """A double as the docs show it: 6 significant digits, always typed as a double (``1.0``)."""
    text = f"{value:.6g}"
    return text if any(c in text for c in '.en') else f"{text}.0"


def doc_value(spec):
    """The default as the docs show it (doubles to 6 significant digits)."""
    value = spec.default
    if isinstance(value, bool):
        return 'true' if value else 'false'
    if isinstance(value, float):
        return doc_float(value)
    if isinstance(value, (list, tuple)):
        return (
            '[' + ', '.join(doc_float(v) if isinstance(v, float) else str(v) for v in value) + ']'
        )
    return str(value) if value != '' else "''"


def allowed(spec):
    """The range, rules and read-only flag of ``spec`` in words."""
    facts = []
    if spec.float_range is not None:
        low, high = spec.float_range
        facts.append(f"{low:g} … {high:g}")
    if spec.integer_range is not None:
        low, high, step = spec.integer_range
        facts.append(f"{low} … {high}" + (f", step {step}" if step > 1 else ''))
    if spec.constraints:
        facts.append(spec.constraints)
    if spec.read_only:
        facts.append('read-only')
    return '; '.join(facts)


def facts(spec):
    """The type, range, rules and read-only flag of ``spec``: how its config comment ends."""
    return '; '.join(part for part in (spec.type_name, allowed(spec)) if part)


# -- renderings ----------------------------------------------------------------------------------
def parameter_file(node):
    """The text of ``node``'s parameter file: every parameter at its default, one comment each."""
    lines = [
        f"# {node.package} {node.executable}: every parameter at its default, with its meaning.",
        f"# Generated from {node.parameters_source}",
        f"# by `{COMMAND}` (scripts/generate_reference.py): do not edit. Copy it, keep what you",
        "# change, and pass the copy:",
        f"#   ros2 run {node.package} {node.executable} --ros-args --params-file my.yaml",
        f"# The key matches a node named {node.node_name} in any namespace; a renamed node",
        "# (-r __node:=NAME) needs NAME there instead.",
        f"/**/{node.node_name}:",
        "  ros__parameters:",
    ]
    for spec in node.parameters:
        lines.append(f"    # {spec.description} [{facts(spec)}]")
        lines.append(f"    {spec.name}: {yaml_value(spec)}")
    return '\n'.join(lines) + '\n'


def cell(text):
    """Text for one markdown table cell."""
    return str(text).replace('|', '\\|').replace('\n', ' ')


def parameter_table(node):
    """The compact markdown table of ``node``'s parameters: name, type and default.

    Each parameter's meaning, range and rules are in its one-line comment in the parameter file,
    which the table's first line links, so the page does not say them twice.
    """
    config_link = f"[`{node.config.split('/', 3)[3]}`](../{node.config})"
    rows = [
        f"Generated from `{node.parameters_source}` by `{COMMAND}`; each parameter's meaning, "
        f"range and rules: its comment in {config_link}.",
        '',
        "| parameter | type | default |",
        "| --- | --- | --- |",
    ]
    for spec in node.parameters:
        type_text = spec.type_name + (', read-only' if spec.read_only else '')
        rows.append(f"| `{spec.name}` | {type_text} | `{cell(doc_value(spec))}` |")
    return '\n'.join(rows)


def topic_table(node):
    """The markdown table of ``node``'s topics."""
    rows = [
        f"Generated from `{node.topics_source}` by `{COMMAND}`; relative names (namespaces and "
        "`-r` remapping apply).",
        '',
        "| topic | type | direction | QoS | what |",
        "| --- | --- | --- | --- | --- |",
    ]
    for topic in node.topics:
        rows.append(
            f"| `{topic.name}` | {topic.type_name} | {topic.direction} | "
            f"{qos_summary(topic.qos)} | {cell(topic.description)} |"
        )
    return '\n'.join(rows)


def replace_blocks(text, blocks, path):
    """``text`` with each generated block's body replaced.

    Raises
    ------
    ValueError
        When a block's markers are missing or appear more than once.
    """
    for name, body in blocks.items():
        pattern = re.compile(
            rf"(<!-- BEGIN GENERATED {re.escape(name)} [^\n]*-->\n).*?"
            rf"(<!-- END GENERATED {re.escape(name)} -->)",
            re.DOTALL,
        )
        matches = len(pattern.findall(text))
        if matches != 1:
            raise ValueError(
                f"{path}: needs exactly one '<!-- BEGIN GENERATED {name} ... -->' ... "
                f"'<!-- END GENERATED {name} -->' pair, found {matches}"
            )
        match = pattern.search(text)
        text = f"{text[: match.end(1)]}{body}\n{text[match.start(2) :]}"
    return text


def rendered(root=REPOSITORY):
    """Every generated file's path and the text it must have (docs: from their current text)."""
    files = {}
    for node in NODES:
        files[root / node.config] = parameter_file(node)
        doc = root / node.doc
        files[doc] = replace_blocks(
            doc.read_text(encoding='utf-8'),
            {'parameters': parameter_table(node), 'topics': topic_table(node)},
            node.doc,
        )
    return files


def stale(root=REPOSITORY):
    """The generated files whose text is not what the declarations give, and their texts."""
    return {
        path: text
        for path, text in rendered(root).items()
        if not path.is_file() or path.read_text(encoding='utf-8') != text
    }


def main(argv=None):
    """Write the stale files (or, with ``--check``, name them and exit 1)."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument(
        '--check', action='store_true', help="change nothing; exit 1 when a file is stale"
    )
    parser.add_argument('--root', type=Path, default=REPOSITORY, help=argparse.SUPPRESS)
    arguments = parser.parse_args(argv)
    outdated = stale(arguments.root)
    for path, text in outdated.items():
        shown = path.relative_to(arguments.root)
        if arguments.check:
            print(f"{shown} is stale: run `{COMMAND}` and commit the result", file=sys.stderr)
        else:
            path.parent.mkdir(parents=True, exist_ok=True)
            path.write_text(text, encoding='utf-8')
            print(f"wrote {shown}")
    return 1 if arguments.check and outdated else 0


if __name__ == '__main__':
    raise SystemExit(main())
