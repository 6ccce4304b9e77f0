"""A robot's serial chain and per-joint limits, read from its URDF (standard library XML parser).

The model is what a planner and a simulator need to know about an arm without ROS: its movable
joints from the root link to a tip link, in chain order, each with its type, axis, origin, range
and limits. Fixed joints are skipped (their links ride on the joint before them); movable joints
off the chain (a gripper's fingers) are listed apart, for a simulator that holds them still.

Rules
-----
* One root link (no parent joint); every link has at most one parent joint; every link is reached
  from the root. Link and joint names are unique.
* Joint types: ``revolute``, ``continuous`` and ``prismatic`` move; ``fixed`` is skipped;
  ``floating`` and ``planar`` are refused anywhere (the arm has a fixed base and one degree of
  freedom per joint). A ``mimic`` joint is refused on the chain (the planner moves every chain
  joint on its own) and listed among the joints off the chain otherwise.
* ``revolute`` and ``prismatic`` joints need ``<limit lower upper effort velocity>`` with
  ``lower < upper`` and positive effort and velocity; a ``continuous`` joint has no range, and its
  optional ``<limit>`` gives velocity and effort. A URDF carries no acceleration or jerk limits:
  they come from MoveIt's joint_limits.yaml (:mod:`.joint_limits_yaml`).
* ``tip_link`` names the chain's last link. Empty, it is found where the movable joints form one
  path from the root: the deepest link that every leaf below the last movable joint hangs from.
  Otherwise the error lists the candidate tips (the tree's leaf links).
* Inertials are read but not required by the model (a planner needs none);
  :meth:`RobotModel.check_inertials` is the simulator's rule: every link a movable joint moves has
  an ``<inertial>`` (PyBullet gives a link without one 1 kg and unit inertia), and the child link
  of each movable joint has a positive mass (a zero mass makes the joint's dynamics singular).
  Links hung by fixed joints behind it (tool and grasp frames) may have zero mass.
"""

import xml.etree.ElementTree as ElementTree
from dataclasses import dataclass, field, replace
from types import MappingProxyType
from typing import Optional

import numpy as np

MOVABLE_TYPES = ('revolute', 'continuous', 'prismatic')
REFUSED_TYPES = ('floating', 'planar')
JOINT_TYPES = MOVABLE_TYPES + REFUSED_TYPES + ('fixed',)
DEFAULT_AXIS = (1.0, 0.0, 0.0)  # the URDF specification's default


class UrdfError(ValueError):
    """A URDF breaks one rule of :mod:`.urdf_model`; the message starts with the file's name.

    Attributes
    ----------
    source : str
        File name (or ``'<string>'``, ``'robot_description'``).
    """

    def __init__(self, source, problem):
        self.source = source
        super().__init__(f"{source}: {problem}")


@dataclass(frozen=True, eq=False)
class JointModel:
    """One movable joint of the model.

    Attributes
    ----------
    name : str
    type : str
        ``'revolute'``, ``'continuous'`` or ``'prismatic'``.
    parent, child : str
        Link names.
    origin_xyz : ndarray, shape (3,)
        The child frame's position in the parent link's frame, m (read-only).
    origin_rpy : ndarray, shape (3,)
        Its roll, pitch, yaw, rad (read-only).
    axis : ndarray, shape (3,)
        Unit axis in the joint frame (read-only).
    position_lower, position_upper : float or None
        Range, rad (m for prismatic); None for none (continuous, or removed by joint_limits.yaml).
    max_velocity : float or None
        rad/s (m/s); None when the URDF gives none (a continuous joint without ``<limit>``).
    max_effort : float or None
        N m (N).
    max_acceleration, max_jerk : float or None
        rad/s^2, rad/s^3 (m/s^2, m/s^3): from joint_limits.yaml only.
    mimic : str or None
        The joint this one mimics (joints off the chain only).
    """

    name: str
    type: str
    parent: str
    child: str
    origin_xyz: np.ndarray
    origin_rpy: np.ndarray
    axis: np.ndarray
    position_lower: Optional[float]
    position_upper: Optional[float]
    max_velocity: Optional[float]
    max_effort: Optional[float]
    max_acceleration: Optional[float] = None
    max_jerk: Optional[float] = None
    mimic: Optional[str] = None

    def __post_init__(self):
        for name in ('origin_xyz', 'origin_rpy', 'axis'):
            array = np.array(getattr(self, name), dtype=float)
            array.setflags(write=False)
            object.__setattr__(self, name, array)

    @property
    def has_range(self):
        """Whether the joint has a position range (bool)."""
        return self.position_lower is not None


@dataclass(frozen=True, eq=False)
class RobotModel:
    """An arm's serial chain from ``root_link`` to ``tip_link``: what planning and simulation need.

    Attributes
    ----------
    name : str
        The URDF's robot name.
    source : str
        Where the URDF came from (messages name it).
    root_link, tip_link : str
    joints : tuple of JointModel
        The chain's movable joints, root to tip.
    other_joints : tuple of JointModel
        Movable joints off the chain (a gripper's fingers), in file order.
    link_masses : mapping
        ``{link name: mass in kg, or None without <inertial>}`` for every link (read-only).
    moved_links : mapping
        ``{link name: the nearest movable joint above it}`` for every link that moves
        (read-only).
    """

    name: str
    source: str
    root_link: str
    tip_link: str
    joints: tuple
    other_joints: tuple = ()
    link_masses: dict = field(default_factory=dict)
    moved_links: dict = field(default_factory=dict)

    def __post_init__(self):
        for name in ('link_masses', 'moved_links'):
            object.__setattr__(self, name, MappingProxyType(dict(getattr(self, name))))

    @property
    def joint_names(self):
        """Names of the chain's movable joints, root to tip (tuple of str)."""
        return tuple(joint.name for joint in self.joints)

    @property
    def dof(self):
        """Number of chain joints (int)."""
        return len(self.joints)

    def with_joints(self, joints, other_joints):
        """The same robot with overlaid joints (same names, same order)."""
        return replace(self, joints=tuple(joints), other_joints=tuple(other_joints))

    def check_inertials(self):
        """Raise UrdfError unless the links that move have what a simulator needs.

        Every moved link has an ``<inertial>``, every movable joint's child link a positive mass
        (the module notes say why); the planner needs no inertials.
        """
        children = {joint.child for joint in self.joints + self.other_joints}
        for link, joint in self.moved_links.items():
            mass = self.link_masses[link]
            if mass is None:
                raise UrdfError(
                    self.source,
                    f"link {link!r} (moved by joint {joint!r}) has no <inertial>; a simulator "
                    "needs its mass and inertia (PyBullet would invent 1 kg and unit inertia)",
                )
            if link in children and not mass > 0:
                raise UrdfError(
                    self.source,
                    f"link {link!r} (the child of joint {joint!r}) has mass {mass}; a simulator "
                    "needs a positive mass there",
                )


def parse_urdf(text, tip_link='', source='<string>'):
    """The robot model of a URDF document.

    Parameters
    ----------
    text : str
        URDF XML (what ``robot_state_publisher`` publishes as ``robot_description``).
    tip_link : str
        The chain's last link; '' to find it (see the module notes).
    source : str
        The document's name in error messages.

    Returns
    -------
    RobotModel
        With no acceleration or jerk limits (:func:`.joint_limits_yaml.apply_joint_limits` adds
        them).

    Raises
    ------
    UrdfError
        If the document breaks a rule of the module notes; the message names the joint or link.
    """
    try:
        root = ElementTree.fromstring(text)
    except ElementTree.ParseError as error:
        raise UrdfError(source, f"not well-formed XML: {error}") from error
    if root.tag != 'robot':
        raise UrdfError(source, f"the root element must be <robot>, got <{root.tag}>")
    tree = _Tree(root, source)
    tip = tree.tip(tip_link)
    chain = tree.path_to(tip)
    chain_names = {element.get('name') for element in chain}
    joints, others = [], []
    for element in tree.joints:
        kind = element.get('type')
        if kind not in MOVABLE_TYPES:
            continue
        on_chain = element.get('name') in chain_names
        if on_chain and element.find('mimic') is not None:
            raise UrdfError(
                source,
                f"joint {element.get('name')!r} on the chain to {tip!r} mimics "
                f"{element.find('mimic').get('joint')!r}; the planner needs independent joints "
                "(choose a tip_link whose chain has no mimic joint)",
            )
        (joints if on_chain else others).append(_joint_model(element, source))
    order = {element.get('name'): index for index, element in enumerate(chain)}
    joints.sort(key=lambda joint: order[joint.name])
    if not joints:
        raise UrdfError(source, f"the chain from {tree.root!r} to {tip!r} has no movable joint")
    return RobotModel(
        name=root.get('name') or '',
        source=source,
        root_link=tree.root,
        tip_link=tip,
        joints=tuple(joints),
        other_joints=tuple(others),
        link_masses=tree.masses,
        moved_links=tree.moved_links(),
    )


class _Tree:
    """The URDF's kinematic tree: links, joints by child link, its root, checked once."""

    def __init__(self, root, source):
        self.source = source
        links = [element.get('name') for element in root.findall('link')]
        self._unique('link', links)
        self.joints = root.findall('joint')
        self._unique('joint', [element.get('name') for element in self.joints])
        self.parent_joint, self.children = {}, {link: [] for link in links}
        for element in self.joints:
            self._check_joint(element, links)
            child = element.find('child').get('link')
            if child in self.parent_joint:
                raise UrdfError(
                    source,
                    f"link {child!r} is the child of joints "
                    f"{self.parent_joint[child].get('name')!r} and {element.get('name')!r}; "
                    "a kinematic tree has one parent per link",
                )
            self.parent_joint[child] = element
            self.children[element.find('parent').get('link')].append(child)
        roots = [link for link in links if link not in self.parent_joint]
        if len(roots) != 1:
            raise UrdfError(
                source,
                f"a robot has one root link (no parent joint), got {roots or 'none'}",
            )
        self.root = roots[0]
        self._check_connected(links)
        self.masses = {
            element.get('name'): _mass(element, source) for element in root.findall('link')
        }

    def _unique(self, kind, names):
        seen = set()
        for name in names:
            if not name:
                raise UrdfError(self.source, f"a <{kind}> has no name")
            if name in seen:
                raise UrdfError(self.source, f"{kind} name {name!r} is used twice")
            seen.add(name)

    def _check_joint(self, element, links):
        name, kind = element.get('name'), element.get('type')
        if kind not in JOINT_TYPES:
            raise UrdfError(
                self.source, f"joint {name!r} has type {kind!r}; URDF's are {list(JOINT_TYPES)}"
            )
        if kind in REFUSED_TYPES:
            raise UrdfError(
                self.source,
                f"joint {name!r} is {kind}; only fixed-base arms with revolute, continuous and "
                "prismatic joints are supported",
            )
        for end in ('parent', 'child'):
            tag = element.find(end)
            link = None if tag is None else tag.get('link')
            if link not in links:
                raise UrdfError(
                    self.source, f"joint {name!r}: <{end} link> {link!r} is not a link of the URDF"
                )

    def _check_connected(self, links):
        reached, stack = set(), [self.root]
        while stack:
            link = stack.pop()
            reached.add(link)
            stack.extend(self.children[link])
        unreached = [link for link in links if link not in reached]
        if unreached:
            raise UrdfError(
                self.source, f"links {unreached} are not reached from the root {self.root!r}"
            )

    def path_to(self, link):
        """The joints from the root to ``link``, root first."""
        path = []
        while link in self.parent_joint:
            path.append(self.parent_joint[link])
            link = path[-1].find('parent').get('link')
        return path[::-1]

    def moved_links(self):
        """``{link: nearest movable joint above it}`` for the links movable joints move."""
        moved, stack = {}, [(self.root, None)]
        while stack:
            link, mover = stack.pop()
            joint = self.parent_joint.get(link)
            if joint is not None and joint.get('type') in MOVABLE_TYPES:
                mover = joint.get('name')
            if mover is not None:
                moved[link] = mover
            stack.extend((child, mover) for child in self.children[link])
        return moved

    def leaves(self):
        """The links without children, in file order."""
        return [link for link, children in self.children.items() if not children]

    def tip(self, tip_link):
        """``tip_link`` checked, or the chain's end found (module notes); raises UrdfError."""
        if tip_link:
            if tip_link not in self.children:
                raise UrdfError(
                    self.source,
                    f"tip_link {tip_link!r} is not a link; candidate tips: {self.leaves()}",
                )
            return tip_link
        movable = {
            element.get('name') for element in self.joints if element.get('type') in MOVABLE_TYPES
        }
        paths = [self.path_to(leaf) for leaf in self.leaves()]
        covering = [path for path in paths if movable <= {element.get('name') for element in path}]
        if not covering:
            raise UrdfError(
                self.source,
                "the movable joints do not form one path from the root, so tip_link is "
                f"required; candidate tips: {self.leaves()}",
            )
        common = covering[0]
        for path in covering[1:]:
            length = next(
                (k for k, (a, b) in enumerate(zip(common, path)) if a is not b),
                min(len(common), len(path)),
            )
            common = common[:length]
        return common[-1].find('child').get('link') if common else self.root


def _floats(element, attribute, default, source, where):
    """A URDF vector attribute (``xyz``, ``rpy``) as shape (3,), or ``default`` when absent."""
    text = None if element is None else element.get(attribute)
    if text is None:
        return np.array(default, dtype=float)
    try:
        values = np.array([float(part) for part in text.split()])
    except ValueError:
        values = np.zeros(0)
    if values.shape != (3,) or not np.all(np.isfinite(values)):
        raise UrdfError(source, f"{where}: {attribute}={text!r} must be three finite numbers")
    return values


def _number(element, attribute, source, where, required):
    """A scalar attribute as a finite float; None when absent and not required."""
    text = element.get(attribute)
    if text is None:
        if required:
            raise UrdfError(source, f"{where}: <{element.tag}> needs {attribute}")
        return None
    try:
        value = float(text)
    except ValueError:
        value = float('nan')
    if not np.isfinite(value):
        raise UrdfError(source, f"{where}: {attribute}={text!r} must be a finite number")
    return value


def _joint_model(element, source):
    """JointModel of a movable ``<joint>``, its limits checked."""
    name, kind = element.get('name'), element.get('type')
    where = f"joint {name!r}"
    origin = element.find('origin')
    axis = _floats(element.find('axis'), 'xyz', DEFAULT_AXIS, source, where)
    norm = float(np.linalg.norm(axis))
    if norm == 0.0:
        raise UrdfError(source, f"{where}: axis xyz must not be zero")
    limit = element.find('limit')
    if limit is None and kind != 'continuous':
        raise UrdfError(source, f"{where}: a {kind} joint needs <limit> with effort and velocity")
    lower = upper = velocity = effort = None
    if limit is not None:
        velocity = _number(limit, 'velocity', source, where, required=True)
        effort = _number(limit, 'effort', source, where, required=True)
        for key, value in (('velocity', velocity), ('effort', effort)):
            if not value > 0:
                raise UrdfError(source, f"{where}: <limit {key}> must be > 0, got {value}")
        if kind != 'continuous':
            lower = _number(limit, 'lower', source, where, required=False) or 0.0
            upper = _number(limit, 'upper', source, where, required=False) or 0.0
            if not lower < upper:
                raise UrdfError(
                    source, f"{where}: <limit lower> must be below upper, got {lower} >= {upper}"
                )
    mimic = element.find('mimic')
    return JointModel(
        name=name,
        type=kind,
        parent=element.find('parent').get('link'),
        child=element.find('child').get('link'),
        origin_xyz=_floats(origin, 'xyz', (0.0, 0.0, 0.0), source, where),
        origin_rpy=_floats(origin, 'rpy', (0.0, 0.0, 0.0), source, where),
        axis=axis / norm,
        position_lower=lower,
        position_upper=upper,
        max_velocity=velocity,
        max_effort=effort,
        mimic=None if mimic is None else mimic.get('joint'),
    )


def _mass(link, source):
    """The link's ``<inertial><mass value>`` in kg, or None without ``<inertial>``."""
    inertial = link.find('inertial')
    if inertial is None:
        return None
    mass = inertial.find('mass')
    if mass is None:
        raise UrdfError(source, f"link {link.get('name')!r}: <inertial> has no <mass>")
    return _number(mass, 'value', source, f"link {link.get('name')!r}", required=True)
