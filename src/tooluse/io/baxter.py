"""Baxter SDK message definitions, topic names and joint names, for bags read without ROS.

The ``.msg`` texts below restate the definitions of the Baxter SDK (``baxter_core_msgs``
of RethinkRobotics' ``baxter_common``) and of ``ar_track_alvar_msgs``, field for field, so
that the MD5 sums rosbags computes from them equal the ones ROS computed when the real
bags were recorded (``tests/io/test_baxter.py`` checks them against the published sums).
ROS 1 bags use the original definitions; ROS 2 bags use the ROS 2 port of the messages
(``builtin_interfaces/Time`` for ``time`` and snake-case ``is_input_only``), which have
the same wire layout.
"""

from __future__ import annotations

from functools import cache
from typing import TYPE_CHECKING, Any

from tooluse._schema import check_arm

if TYPE_CHECKING:
    from rosbags.typesys.store import Typestore

#: Joint names of one Baxter arm, in the order of the SDK (``Limb.joint_names()``).
JOINT_SUFFIXES: tuple[str, ...] = ("s0", "s1", "e0", "e1", "w0", "w1", "w2")

#: The Rethink electric gripper's hardware id (``EndEffectorState.id``).
ELECTRIC_GRIPPER_ID = 65538

EndpointState = "baxter_core_msgs/msg/EndpointState"
EndEffectorState = "baxter_core_msgs/msg/EndEffectorState"
EndEffectorCommand = "baxter_core_msgs/msg/EndEffectorCommand"
DigitalIOState = "baxter_core_msgs/msg/DigitalIOState"
JointCommand = "baxter_core_msgs/msg/JointCommand"
AlvarMarker = "ar_track_alvar_msgs/msg/AlvarMarker"
AlvarMarkers = "ar_track_alvar_msgs/msg/AlvarMarkers"
JointState = "sensor_msgs/msg/JointState"
PoseStamped = "geometry_msgs/msg/PoseStamped"
TFMessage = "tf2_msgs/msg/TFMessage"

#: JointCommand.mode for position control.
POSITION_MODE = 1


def joint_names(arm: str) -> tuple[str, ...]:
    """The seven joint names of ``arm`` as Baxter publishes them (``left_s0`` ...)."""
    check_arm("arm", arm)
    return tuple(f"{arm}_{s}" for s in JOINT_SUFFIXES)


_ENDPOINT_STATE = """\
Header header
geometry_msgs/Pose pose
geometry_msgs/Twist twist
geometry_msgs/Wrench wrench
"""

_END_EFFECTOR_STATE = """\
#
{time} timestamp              # time when state was updated
uint32 id                   # EndEffectorId
#
# The following State fields are tristate: 0 = false; 1 = true; 2 = unknown/unsupported
  uint8   STATE_FALSE = 0
  uint8   STATE_TRUE = 1
  uint8   STATE_UNKNOWN = 2
#
uint8   enabled             # true if enabled
uint8   calibrated          # true if calibration has completed
uint8   ready               # true if ready to grip
uint8   moving              # true if moving
uint8   gripping            # true if gripping
uint8   missed  # true if GRIP/GOTO/SET was commanded and the gripper reaches the end of travel
uint8   error               # true if the gripper is in an error state
uint8   reverse             # true if the gripper is in reverse mode
#
float32 position            # position as a percentage of the max position;      0=closed - 100=open
#
  float32 POSITION_CLOSED = 0.0
  float32 POSITION_OPEN   = 100.0
#
float32 force               # force as a percentage of max force;                0=none   - 100=max
#
  float32 FORCE_MIN = 0.0
  float32 FORCE_MAX = 100.0
#
string state                # JSON: other state information
#
string command              # from the last command message
string command_sender
uint32 command_sequence
#
"""

_END_EFFECTOR_COMMAND = """\
## Command to be sent to an end effector
uint32 id       # target end effector id
string command  # operation to perform
# Well known commands:
string   CMD_NO_OP           = no_op
string   CMD_SET             = set
string   CMD_CONFIGURE       = configure
string   CMD_REBOOT          = reboot
string   CMD_RESET           = reset
string   CMD_CALIBRATE       = calibrate
string   CMD_CLEAR_CALIBRATION = clear_calibration
string   CMD_PREPARE_TO_GRIP = prepare_to_grip
string   CMD_GRIP            = grip
string   CMD_RELEASE         = release
string   CMD_GO              = go
string   CMD_STOP            = stop
#
string args     # JSON arguments to the command
#
string sender   # optional identifier, returned in state when the command is handled
uint32 sequence # optional sequence number, return in state when the command is handled
"""

_DIGITAL_IO_STATE = """\
int8 state
bool {input_only}

int8 OFF = 0
int8 ON  = 1
int8 PRESSED = 1
int8 UNPRESSED = 0
"""

_JOINT_COMMAND = """\
int32 mode
float64[] command
string[]  names

int32 POSITION_MODE=1
int32 VELOCITY_MODE=2
int32 TORQUE_MODE=3
int32 RAW_POSITION_MODE=4
"""

_ALVAR_MARKER = """\
{header} header
uint32 id
uint32 confidence
geometry_msgs/PoseStamped pose
"""

_ALVAR_MARKERS = """\
{header} header
AlvarMarker[] markers
"""


_TF_MESSAGE = """\
geometry_msgs/TransformStamped[] transforms
"""


def definitions(ros_version: int) -> dict[str, str]:
    """The ``.msg`` text of every Baxter/ar_track_alvar type, for ROS ``ros_version`` 1 or 2.

    ROS 1 also gets ``tf2_msgs/TFMessage`` (for ``/tf_static``), which rosbags' Noetic store
    does not ship.
    """
    if ros_version not in (1, 2):
        raise ValueError(f"ros_version must be 1 or 2, got {ros_version!r}")
    ros1 = ros_version == 1
    extra = {TFMessage: _TF_MESSAGE} if ros1 else {}  # the Noetic store lacks tf2_msgs
    return extra | {
        EndpointState: _ENDPOINT_STATE if ros1 else _ENDPOINT_STATE.replace(
            "Header", "std_msgs/Header"
        ),
        EndEffectorState: _END_EFFECTOR_STATE.format(
            time="time" if ros1 else "builtin_interfaces/Time"
        ),
        EndEffectorCommand: _END_EFFECTOR_COMMAND,
        DigitalIOState: _DIGITAL_IO_STATE.format(
            input_only="isInputOnly" if ros1 else "is_input_only"
        ),
        JointCommand: _JOINT_COMMAND,
        AlvarMarker: _ALVAR_MARKER.format(header="Header" if ros1 else "std_msgs/Header"),
        AlvarMarkers: _ALVAR_MARKERS.format(header="Header" if ros1 else "std_msgs/Header"),
    }


@cache
def typestore(ros_version: int) -> Typestore:
    """A rosbags type store with the standard messages and the Baxter ones registered.

    ROS 1 uses the Noetic store (``std_msgs/Header`` with ``seq``), ROS 2 the Humble store.
    The returned store is shared: do not register further types in it.
    """
    from rosbags.typesys import Stores, get_types_from_msg, get_typestore

    store = get_typestore(Stores.ROS1_NOETIC if ros_version == 1 else Stores.ROS2_HUMBLE)
    types: dict[str, Any] = {}
    for name, text in definitions(ros_version).items():
        types.update(get_types_from_msg(text, name))
    store.register(types)
    return store


def md5sum(typename: str) -> str:
    """The ROS 1 MD5 sum of ``typename`` as rosbags computes it from our definitions."""
    return typestore(1).generate_msgdef(typename, ros_version=1)[1]


__all__ = [
    "ELECTRIC_GRIPPER_ID",
    "JOINT_SUFFIXES",
    "POSITION_MODE",
    "AlvarMarker",
    "AlvarMarkers",
    "DigitalIOState",
    "EndEffectorCommand",
    "EndEffectorState",
    "EndpointState",
    "JointCommand",
    "JointState",
    "PoseStamped",
    "TFMessage",
    "definitions",
    "joint_names",
    "md5sum",
    "typestore",
]
