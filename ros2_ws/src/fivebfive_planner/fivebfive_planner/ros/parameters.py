"""ROS parameters from one table: descriptors, validation without side effects, apply after set.

A node lists its parameters as :class:`ParameterSpec` rows and writes one pure function,
``settings_from_values(values) -> settings``, that validates them as a whole and raises
``InvalidParameterValueException`` naming the parameter, its value and the rule.
:class:`NodeParameters` then declares the rows, refuses a bad change in rclpy's on-set callback
(which must have no side effects: rclcpp's parameter design) and hands the new settings to the
node in the post-set callback. The same tables generate the parameter reference in ``docs/`` and
each package's ``config/*.yaml``.
"""

from dataclasses import dataclass
from typing import Optional

from rcl_interfaces.msg import (
    FloatingPointRange,
    IntegerRange,
    ParameterDescriptor,
    ParameterType,
    SetParametersResult,
)
from rclpy.exceptions import ParameterException

TYPE_NAMES = {
    ParameterType.PARAMETER_BOOL: 'bool',
    ParameterType.PARAMETER_INTEGER: 'integer',
    ParameterType.PARAMETER_DOUBLE: 'double',
    ParameterType.PARAMETER_STRING: 'string',
    ParameterType.PARAMETER_DOUBLE_ARRAY: 'double[]',
    ParameterType.PARAMETER_STRING_ARRAY: 'string[]',
}


@dataclass(frozen=True)
class ParameterSpec:
    """One declared parameter: name, default and what its descriptor says.

    Attributes
    ----------
    name : str
    default : bool, int, float, str or list
    description : str
        One or two sentences with the unit, for the descriptor, the docs and the config file.
    type : int
        A ``rcl_interfaces.msg.ParameterType`` constant.
    read_only : bool
        Structural parameters, fixed after start-up.
    float_range, integer_range : tuple, optional
        ``(from, to)`` for doubles; ``(from, to, step)`` for integers.
    constraints : str
        Further rules in words (``additional_constraints``).
    dynamic_typing : bool
        Accept any type (``method`` takes the integer 353 as the name '353').
    """

    name: str
    default: object
    description: str
    type: int
    read_only: bool = False
    float_range: Optional[tuple] = None
    integer_range: Optional[tuple] = None
    constraints: str = ''
    dynamic_typing: bool = False

    @property
    def type_name(self):
        """str: the type as the docs write it (``double[]``, ``string``, ...)."""
        return TYPE_NAMES[self.type]

    def descriptor(self):
        """The ``rcl_interfaces/ParameterDescriptor`` this row declares."""
        descriptor = ParameterDescriptor(
            description=self.description,
            type=self.type,
            read_only=self.read_only,
            additional_constraints=self.constraints,
            dynamic_typing=self.dynamic_typing,
        )
        if self.float_range is not None:
            low, high = self.float_range
            descriptor.floating_point_range = [
                FloatingPointRange(from_value=low, to_value=high, step=0.0)
            ]
        if self.integer_range is not None:
            low, high, step = self.integer_range
            descriptor.integer_range = [IntegerRange(from_value=low, to_value=high, step=step)]
        return descriptor


class NodeParameters:
    """A node's declared parameters and the validated settings made from them.

    Parameters
    ----------
    node : rclpy.node.Node
    specs : sequence of ParameterSpec
    settings_from_values : callable
        ``settings_from_values(values: dict) -> settings``; raises
        ``rclpy.exceptions.ParameterException`` (``InvalidParameterValueException``) for a bad set.
    on_change : callable, optional
        ``on_change(previous, settings)``, called after an accepted change has been set.

    Raises
    ------
    rclpy.exceptions.ParameterException
        When an override (``-p``, ``--params-file``, ``parameter_overrides``) is invalid.
    """

    def __init__(self, node, specs, settings_from_values, on_change=None):
        self._node = node
        self._names = [spec.name for spec in specs]
        self._settings_from_values = settings_from_values
        self._on_change = on_change
        for spec in specs:
            node.declare_parameter(spec.name, spec.default, spec.descriptor())
        self._settings = settings_from_values(self.values())
        node.add_on_set_parameters_callback(self._validate)
        node.add_post_set_parameters_callback(self._apply)

    @property
    def settings(self):
        """The settings made from the parameters in force."""
        return self._settings

    def reload(self, settings_from_values):
        """Validate the parameters in force anew with ``settings_from_values`` and keep it.

        For a node whose settings depend on more than its parameters (the planner's arm): the
        new function validates every later change too. Raises as ``settings_from_values`` does,
        and then changes nothing.
        """
        settings = settings_from_values(self.values())
        self._settings_from_values = settings_from_values
        self._settings = settings

    def values(self, changes=()):
        """Every declared parameter's value by name, with ``changes`` (Parameter list) applied."""
        values = {name: self._node.get_parameter(name).value for name in self._names}
        values.update({parameter.name: parameter.value for parameter in changes})
        return values

    def _validate(self, parameters):
        """On-set callback: accept or refuse the change as a whole, changing nothing."""
        try:
            self._settings_from_values(self.values(parameters))
        except ParameterException as error:
            return SetParametersResult(successful=False, reason=str(error))
        return SetParametersResult(successful=True)

    def _apply(self, parameters):
        """Post-set callback: the change is in force, so its settings are too."""
        previous = self._settings
        self._settings = self._settings_from_values(self.values())
        if self._on_change is not None:
            self._on_change(previous, self._settings)
