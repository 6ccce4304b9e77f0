"""YAML files read node by node, so every error names the file, the line and the field.

The project's file formats (taught waypoints, MoveIt's joint limits) read their documents with
:class:`YamlDocument`; its checks raise the format's own :class:`FileFormatError` subclass.
"""

import numpy as np
import yaml


class FileFormatError(ValueError):
    """A file breaks one rule of its format.

    Attributes
    ----------
    source : str
        File name (or ``'<string>'``).
    line : int or None
        1-based line of the offending node.
    field : str
        Where in the document, e.g. ``'joint_limits.panda_joint1.max_velocity'``.
    """

    def __init__(self, source, line, field, problem):
        self.source, self.line, self.field = source, line, field
        where = source if line is None else f"{source}:{line}"
        super().__init__(f"{where}: {field}: {problem}")


class YamlDocument:
    """The composed YAML node tree of one file, and checks that read its values with their line.

    Parameters
    ----------
    text : str
        The file's YAML.
    source : str
        Its name in messages.
    error_class : type
        The :class:`FileFormatError` subclass every check raises.

    Raises
    ------
    FileFormatError
        ``error_class``, if the text is not valid YAML.
    """

    def __init__(self, text, source, error_class):
        self.source, self._error = source, error_class
        loader = yaml.SafeLoader(text)
        try:
            self.root = loader.get_single_node()
        except yaml.MarkedYAMLError as error:
            mark = error.problem_mark or error.context_mark
            raise self._error(
                source,
                None if mark is None else mark.line + 1,
                'document',
                f"not valid YAML: {error.problem}",
            ) from error
        except yaml.YAMLError as error:
            raise self._error(source, None, 'document', f"not valid YAML: {error}") from error
        finally:
            loader.dispose()
        self._loader = yaml.SafeLoader('')

    def fail(self, node, field, problem):
        """Raise the format's error for ``node`` (its line; None: the whole document)."""
        raise self._error(
            self.source, None if node is None else node.start_mark.line + 1, field, problem
        )

    def scalar(self, node):
        """The Python value of a scalar node (YAML 1.1 core types, as ``yaml.safe_load`` gives)."""
        return self._loader.construct_object(node, deep=True)

    def mapping(self, node, field, allowed):
        """A mapping node as ``{key: value node}``.

        Rejects other kinds, duplicate and unknown keys.
        """
        if not isinstance(node, yaml.MappingNode):
            self.fail(
                node, field, f"must be a mapping with keys {list(allowed)}, got {self._kind(node)}"
            )
        items = {}
        for key_node, value_node in node.value:
            key = self.scalar(key_node) if isinstance(key_node, yaml.ScalarNode) else None
            name = f"{field}.{key}" if field else str(key)
            if key not in allowed:
                self.fail(key_node, name, f"unknown key {key!r}; allowed keys are {list(allowed)}")
            if key in items:
                self.fail(
                    key_node,
                    name,
                    f"key {key!r} given twice (first on line {items[key].start_mark.line + 1})",
                )
            items[key] = value_node
        return items

    def sequence(self, node, field):
        """A sequence node's items; other kinds are rejected."""
        if not isinstance(node, yaml.SequenceNode):
            self.fail(node, field, f"must be a list, got {self._kind(node)}")
        return node.value

    def number(self, node, field):
        """A finite float from a scalar node that YAML reads as an int or a float.

        A bool or a string is rejected.
        """
        value = self.scalar(node) if isinstance(node, yaml.ScalarNode) else None
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            shown = repr(value) if isinstance(node, yaml.ScalarNode) else self._kind(node)
            self.fail(node, field, f"must be a number, got {shown}")
        if not np.isfinite(value):
            self.fail(node, field, f"must be finite, got {value}")
        return float(value)

    def boolean(self, node, field):
        """A bool from a scalar node that YAML reads as one (``true``, ``false``, ...)."""
        value = self.scalar(node) if isinstance(node, yaml.ScalarNode) else None
        if not isinstance(value, bool):
            shown = repr(value) if isinstance(node, yaml.ScalarNode) else self._kind(node)
            self.fail(node, field, f"must be true or false, got {shown}")
        return value

    def string(self, node, field):
        """A non-empty string from a scalar node."""
        value = self.scalar(node) if isinstance(node, yaml.ScalarNode) else None
        if not isinstance(value, str) or not value:
            shown = repr(value) if isinstance(node, yaml.ScalarNode) else self._kind(node)
            self.fail(node, field, f"must be a non-empty string, got {shown}")
        return value

    @staticmethod
    def _kind(node):
        return {yaml.MappingNode: 'a mapping', yaml.SequenceNode: 'a list'}.get(
            type(node), 'a scalar'
        )
