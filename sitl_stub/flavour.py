"""The two autopilot flavours and every behaviour in which they differ (INTEROP.md §1.10, §6, §7).

Everything flavour-dependent is a field of :class:`FlavourTraits`, so the rest of the code
asks ``traits.home_at_seq0`` rather than ``flavour is ARDUPILOT``.
"""

from __future__ import annotations

from dataclasses import dataclass
from enum import Enum

__all__ = ["Flavour", "FlavourTraits", "traits_for"]

# MAV_AUTOPILOT
_MAV_AUTOPILOT_ARDUPILOTMEGA = 3
_MAV_AUTOPILOT_PX4 = 12
# MAV_MISSION_RESULT
_MAV_MISSION_ERROR = 1
_MAV_MISSION_DENIED = 14
# MAV_RESULT
_MAV_RESULT_DENIED = 2
_MAV_RESULT_FAILED = 4


class Flavour(Enum):
    """Which autopilot the stub imitates."""

    PX4 = "px4"
    ARDUPILOT = "ardupilot"


@dataclass(frozen=True, slots=True)
class FlavourTraits:
    """Flavour-dependent behaviour; times are in simulated seconds."""

    flavour: Flavour
    #: HEARTBEAT.autopilot (MAV_AUTOPILOT).
    mav_autopilot: int
    #: Mission seq 0 is home: uploads to it are dropped, downloads return home there.
    home_at_seq0: bool
    #: Upload items are requested with MISSION_REQUEST_INT (else deprecated MISSION_REQUEST).
    request_int: bool
    #: Re-request the expected item after this long without it.
    item_retry_s: float
    #: Abandon an upload (MISSION_ACK OPERATION_CANCELLED) after this long without progress.
    transfer_timeout_s: float
    #: MISSION_ACK type for a partner that is not the one currently uploading.
    busy_result: int
    #: An error MISSION_ACK for an item ends the upload (PX4); ArduPilot lets it be retried.
    error_ends_upload: bool
    #: Out-of-order items draw MISSION_ACK INVALID_SEQUENCE before the re-request.
    ack_out_of_order: bool
    #: A MISSION_ACK from the uploader cancels the upload.
    cancel_by_ack: bool
    #: Unknown mission commands are stored (and skipped in flight) instead of UNSUPPORTED.
    accept_unknown_commands: bool
    #: Terrain frames 10/11 are accepted (flown as relative: the world is flat).
    terrain_frames: bool
    #: MISSION_CLEAR_ALL is refused (MAV_MISSION_ERROR) while armed and flying the mission.
    clear_refused_in_mission: bool
    #: After an in-flight upload the cached current nav item is flown to completion.
    keep_cached_nav_item: bool
    #: Telemetry streams are off until requested (SET_MESSAGE_INTERVAL / REQUEST_DATA_STREAM).
    streams_on_request: bool
    #: Mode changes during boot are ACKed, then reverted when boot ends.
    revert_boot_mode_changes: bool
    #: Read-back: frames 5/6/11 become 0/3/10, ``current`` is 0, z is rounded to cm.
    ardupilot_readback: bool
    #: Read-back as real PX4: only the params each command uses, yaw wrapped, ``_INT``
    #: frames, fence autocontinue 0 (:func:`sitl_stub.storage.px4_stored`).
    px4_readback: bool
    #: Read-back marks the current item with ``current = 1``.
    mark_current_on_readback: bool
    #: SET_MODE (message 11) is answered with a COMMAND_ACK.
    ack_set_mode_message: bool
    #: Messages whose rate SET_MESSAGE_INTERVAL cannot change (refused with
    #: MAV_RESULT_FAILED; they keep their default rate): real PX4's MISSION_CURRENT.
    fixed_rate_streams: frozenset[int]
    #: MAV_CMD_DO_SET_MISSION_CURRENT is supported (real PX4 at the shared revision answers
    #: UNSUPPORTED; MISSION_SET_CURRENT works in both).
    set_current_command: bool
    #: MAV_RESULT for a command refused in the current state.
    refused_result: int
    default_warmup_s: float
    default_boot_s: float
    #: STATUSTEXT sent when arming is refused during warm-up.
    prearm_text: str


_PX4 = FlavourTraits(
    flavour=Flavour.PX4,
    mav_autopilot=_MAV_AUTOPILOT_PX4,
    home_at_seq0=False,
    request_int=True,
    item_retry_s=0.25,
    transfer_timeout_s=5.0,
    busy_result=_MAV_MISSION_ERROR,
    error_ends_upload=True,
    ack_out_of_order=False,
    cancel_by_ack=True,
    accept_unknown_commands=False,
    terrain_frames=False,
    clear_refused_in_mission=False,
    keep_cached_nav_item=False,
    streams_on_request=False,
    revert_boot_mode_changes=False,
    ardupilot_readback=False,
    px4_readback=True,
    mark_current_on_readback=True,
    ack_set_mode_message=False,
    fixed_rate_streams=frozenset({42}),
    set_current_command=False,
    refused_result=_MAV_RESULT_DENIED,
    default_warmup_s=2.0,
    default_boot_s=0.0,
    prearm_text="Preflight Fail: No valid global position estimate",
)

_ARDUPILOT = FlavourTraits(
    flavour=Flavour.ARDUPILOT,
    mav_autopilot=_MAV_AUTOPILOT_ARDUPILOTMEGA,
    home_at_seq0=True,
    request_int=False,
    item_retry_s=1.0,
    transfer_timeout_s=8.0,
    busy_result=_MAV_MISSION_DENIED,
    error_ends_upload=False,
    ack_out_of_order=True,
    cancel_by_ack=False,
    accept_unknown_commands=True,
    terrain_frames=True,
    clear_refused_in_mission=True,
    keep_cached_nav_item=True,
    streams_on_request=True,
    revert_boot_mode_changes=True,
    ardupilot_readback=True,
    px4_readback=False,
    mark_current_on_readback=False,
    ack_set_mode_message=True,
    fixed_rate_streams=frozenset(),
    set_current_command=True,
    refused_result=_MAV_RESULT_FAILED,
    default_warmup_s=20.0,
    default_boot_s=3.0,
    prearm_text="PreArm: Need Position Estimate",
)


def traits_for(flavour: Flavour) -> FlavourTraits:
    """The traits of a flavour.

    >>> traits_for(Flavour.ARDUPILOT).mav_autopilot
    3
    """
    return _PX4 if flavour is Flavour.PX4 else _ARDUPILOT
