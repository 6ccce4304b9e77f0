"""The demo bag's own ``/tf`` encoder writes exactly the bytes rosbags would."""

import numpy as np
from fivebfive_planner.robot.youbot_urdf import arm_joints, joint_transforms
from fivebfive_sim_bridge.demo.bag import TF_TYPE, tf_cdr
from hypothesis import given, settings
from hypothesis import strategies as st
from rosbags.typesys import Stores, get_typestore

TYPESTORE = get_typestore(Stores.ROS2_JAZZY)
TYPES = TYPESTORE.types


def rosbags_tf(joints, stamp, translations, quaternions):
    time = TYPES['builtin_interfaces/msg/Time'](
        sec=int(stamp // 1_000_000_000), nanosec=int(stamp % 1_000_000_000)
    )
    transforms = [
        TYPES['geometry_msgs/msg/TransformStamped'](
            header=TYPES['std_msgs/msg/Header'](stamp=time, frame_id=joint.parent),
            child_frame_id=joint.child,
            transform=TYPES['geometry_msgs/msg/Transform'](
                translation=TYPES['geometry_msgs/msg/Vector3'](*map(float, translations[j])),
                rotation=TYPES['geometry_msgs/msg/Quaternion'](*map(float, quaternions[j])),
            ),
        )
        for j, joint in enumerate(joints)
    ]
    return bytes(TYPESTORE.serialize_cdr(TYPES[TF_TYPE](transforms=transforms), TF_TYPE))


@settings(max_examples=50, deadline=None)
@given(
    seed=st.integers(0, 2**32 - 1),
    count=st.integers(1, 20),
    # Any chain prefix: frame names of other lengths move the fields' alignment.
    joints=st.integers(1, 6),
)
def test_tf_bytes_equal_rosbags_serialization(seed, count, joints):
    rng = np.random.default_rng(seed)
    chain = arm_joints()[:joints]
    translations, quaternions = joint_transforms(rng.uniform(-3, 3, (count, 5)))
    translations = np.resize(translations, (joints, 3))
    quaternions = np.resize(quaternions, (count, joints, 4))
    stamps = rng.integers(0, 2**31 * 1_000_000_000, count)  # int32 seconds, as the bridge's
    encoded = tf_cdr(chain, stamps, translations, quaternions)
    assert len(encoded) == count
    for k in range(count):
        assert encoded[k] == rosbags_tf(chain, stamps[k], translations, quaternions[k])
