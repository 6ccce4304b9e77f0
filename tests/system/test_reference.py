"""The generated parameter files and docs tables are current, and say what the declarations say.

``scripts/generate_reference.py`` (``make reference``) renders them from the nodes' own tables; a
stale file fails here, named, with the command that regenerates it.
"""

import importlib.util
import re
import shutil
from pathlib import Path

import pytest
import yaml
from fivebfive_planner.ros.parameters import ParameterSpec
from rcl_interfaces.msg import ParameterType

REPOSITORY = Path(__file__).resolve().parents[2]
SCRIPT = REPOSITORY / 'scripts' / 'generate_reference.py'


def load_generator():
    spec = importlib.util.spec_from_file_location('generate_reference', SCRIPT)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


generator = load_generator()


def test_every_generated_file_is_current():
    stale = sorted(str(path.relative_to(REPOSITORY)) for path in generator.stale())
    assert not stale, f"stale generated files {stale}: run `make reference` and commit the result"


@pytest.fixture
def copy_of_the_generated_files(tmp_path):
    for path in generator.rendered():
        target = tmp_path / path.relative_to(REPOSITORY)
        target.parent.mkdir(parents=True, exist_ok=True)
        shutil.copyfile(path, target)
    return tmp_path


def test_check_names_a_stale_file_and_the_command(copy_of_the_generated_files, capsys):
    root = copy_of_the_generated_files
    config = root / 'ros2_ws/src/fivebfive_planner/config/planner_node.yaml'
    config.write_text(config.read_text().replace('sample_period: 0.01', 'sample_period: 0.02'))
    doc = root / 'docs/bridge.md'
    doc.write_text(doc.read_text().replace('| `max_points` |', '| `max_pointz` |'))
    assert generator.main(['--check', '--root', str(root)]) == 1
    errors = capsys.readouterr().err
    assert "ros2_ws/src/fivebfive_planner/config/planner_node.yaml is stale" in errors
    assert "docs/bridge.md is stale" in errors and "make reference" in errors
    assert "planner.md" not in errors
    # Without --check the same call regenerates them.
    assert generator.main(['--root', str(root)]) == 0
    assert generator.main(['--check', '--root', str(root)]) == 0


def test_missing_markers_are_named(copy_of_the_generated_files):
    doc = copy_of_the_generated_files / 'docs/planner.md'
    doc.write_text(doc.read_text().replace('<!-- END GENERATED topics -->', ''))
    with pytest.raises(ValueError, match=r"docs/planner.md: needs exactly one .*topics.*found 0"):
        generator.rendered(copy_of_the_generated_files)


@pytest.mark.parametrize('node', generator.NODES, ids=lambda node: node.executable)
def test_the_parameter_file_holds_every_default_with_its_type(node):
    document = yaml.safe_load((REPOSITORY / node.config).read_text())
    assert list(document) == [f"/**/{node.node_name}"]
    values = document[f"/**/{node.node_name}"]['ros__parameters']
    assert list(values) == [spec.name for spec in node.parameters]
    python_types = {
        ParameterType.PARAMETER_BOOL: bool,
        ParameterType.PARAMETER_INTEGER: int,
        ParameterType.PARAMETER_DOUBLE: float,
        ParameterType.PARAMETER_STRING: str,
        ParameterType.PARAMETER_DOUBLE_ARRAY: float,
        ParameterType.PARAMETER_STRING_ARRAY: str,
    }
    for spec in node.parameters:
        value = values[spec.name]
        assert value == spec.default, spec.name
        elements = value if isinstance(value, list) else [value]
        assert all(type(v) is python_types[spec.type] for v in elements), (spec.name, value)


@pytest.mark.parametrize('node', generator.NODES, ids=lambda node: node.executable)
def test_the_docs_table_lists_every_parameter_and_links_the_file_that_explains_it(node):
    text = (REPOSITORY / node.doc).read_text(encoding='utf-8')
    table = text.split('<!-- BEGIN GENERATED parameters', 1)[1].split('<!-- END GENERATED', 1)[0]
    assert f"](../{node.config})" in table
    rows = re.findall(r'^\| `(\w+)` \| ([^|]+) \|', table, re.MULTILINE)
    assert [name for name, _ in rows] == [spec.name for spec in node.parameters]
    read_only = {name for name, type_text in rows if type_text.endswith(', read-only')}
    assert read_only == {spec.name for spec in node.parameters if spec.read_only}


def test_every_parameter_has_a_one_line_comment_above_it():
    for node in generator.NODES:
        lines = (REPOSITORY / node.config).read_text().splitlines()
        for spec in node.parameters:
            (index,) = [k for k, line in enumerate(lines) if line.startswith(f"    {spec.name}:")]
            assert lines[index - 1] == f"    # {spec.description} [{generator.facts(spec)}]"


@pytest.mark.parametrize(
    'default, type_, text',
    [
        (1.0, ParameterType.PARAMETER_DOUBLE, '1.0'),
        (1e-5, ParameterType.PARAMETER_DOUBLE, '1.0e-05'),
        (2.5e16, ParameterType.PARAMETER_DOUBLE, '2.5e+16'),
        (float('inf'), ParameterType.PARAMETER_DOUBLE, '.inf'),
        ([1.0, float('-inf')], ParameterType.PARAMETER_DOUBLE_ARRAY, '[1.0, -.inf]'),
        ('353', ParameterType.PARAMETER_STRING, "'353'"),
        ("it's", ParameterType.PARAMETER_STRING, "'it''s'"),
        (True, ParameterType.PARAMETER_BOOL, 'true'),
        (7, ParameterType.PARAMETER_INTEGER, '7'),
    ],
)
def test_yaml_values_keep_their_ros_type(default, type_, text):
    spec = ParameterSpec('p', default, 'd', type_)
    assert generator.yaml_value(spec) == text
    assert yaml.safe_load(text) == default


def test_an_empty_array_default_is_refused():
    spec = ParameterSpec('names', [], 'd', ParameterType.PARAMETER_STRING_ARRAY)
    with pytest.raises(ValueError, match="parameter 'names': an empty array default"):
        generator.yaml_value(spec)
