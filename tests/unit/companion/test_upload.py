"""The mission protocol state machines, message by message (no sockets)."""

from __future__ import annotations

import pytest

from companion import messages as m
from companion.messages import MissionItem, MissionResult
from companion.upload import DownloadMachine, TransferTiming, UploadMachine

OWN = (1, 191)
VEHICLE = (1, 1)


def _items(n: int, mission_type: int = 0) -> list[MissionItem]:
    return [MissionItem(seq=i, frame=3, command=16, param2=5.0, x=470000000 + i,
                        y=80000000 + i, z=50.0, mission_type=mission_type) for i in range(n)]


def _upload(n: int = 3, **kw: object) -> UploadMachine:
    return UploadMachine(_items(n), target=VEHICLE, own=OWN, **kw)  # type: ignore[arg-type]


def test_upload_px4_flow_answers_request_int_and_finishes_on_ack() -> None:
    up = _upload(3)
    out = up.start(0.0)
    assert out == [m.MissionCount(1, 1, 3, 0, 0)]
    for seq in range(3):
        out = up.on_message(m.MissionRequestInt(1, 191, seq), 0.1 * seq)
        assert len(out) == 1 and isinstance(out[0], m.MissionItemInt)
        assert out[0].item() == _items(3)[seq]
        assert (out[0].target_system, out[0].target_component) == VEHICLE
    assert not up.finished
    assert up.on_message(m.MissionAck(1, 191, MissionResult.ACCEPTED), 0.5) == []
    assert up.succeeded and up.deadline_s is None


def test_upload_answers_deprecated_mission_request_like_ardupilot_sends() -> None:
    up = _upload(2)
    up.start(0.0)
    out = up.on_message(m.MissionRequest(1, 191, 0), 0.0)
    assert isinstance(out[0], m.MissionItemInt) and out[0].seq == 0


@pytest.mark.parametrize("msg", [
    m.MissionRequestInt(1, 190, 0),          # QGC's component
    m.MissionRequestInt(2, 191, 0),          # another system
    m.MissionRequestInt(1, 191, 0, mission_type=1),  # a fence transfer
    m.MissionRequestInt(1, 191, 7),          # out of range
    m.MissionAck(1, 190, MissionResult.ERROR),
    m.MissionAck(1, 191, MissionResult.ERROR, mission_type=1),
])
def test_upload_ignores_traffic_not_for_this_transfer(msg: m.Message) -> None:
    up = _upload(3)
    up.start(0.0)
    assert up.on_message(msg, 0.1) == []
    assert not up.finished and up.ignored == 1


def test_upload_resends_count_then_item_on_silence_and_fails_after_retries() -> None:
    up = _upload(3)
    up.start(0.0)
    assert up.deadline_s == pytest.approx(1.5)
    assert up.on_timeout(1.5) == [m.MissionCount(1, 1, 3, 0, 0)]
    up.on_message(m.MissionRequestInt(1, 191, 0), 1.6)
    assert up.deadline_s == pytest.approx(1.6 + 0.25)
    now = 1.85
    for _ in range(5):
        out = up.on_timeout(now)
        assert isinstance(out[0], m.MissionItemInt) and out[0].seq == 0
        now += 0.25
    assert up.on_timeout(now) == []
    assert up.finished and not up.succeeded and up.error is not None
    assert str(up.error) == ("no MISSION_REQUEST(_INT) for seq 1 (mission upload) within "
                             "1.50 s (5 retries)")
    assert up.error.step == "item 0 (command 16)" and up.error.result is None


def test_upload_a_valid_request_resets_the_retry_count() -> None:
    up = _upload(2)
    up.start(0.0)
    up.on_message(m.MissionRequestInt(1, 191, 0), 0.0)
    for k in range(4):
        up.on_timeout(0.25 * (k + 1))
    up.on_message(m.MissionRequestInt(1, 191, 0), 1.1)  # the vehicle re-requests
    assert up.retries == 0
    up.on_message(m.MissionRequestInt(1, 191, 1), 1.2)
    assert up.deadline_s == pytest.approx(1.2 + 1.5)  # waiting for the ACK now


def test_upload_last_item_waits_for_ack_with_the_ack_timeout() -> None:
    up = _upload(1)
    up.start(0.0)
    up.on_message(m.MissionRequestInt(1, 191, 0), 0.1)
    for k in range(6):
        up.on_timeout(0.1 + 1.5 * (k + 1))
    assert up.error is not None
    assert "MISSION_ACK after the last item (seq 0, mission upload) within 9.00 s" in \
        str(up.error)


def test_upload_denied_backs_off_then_restarts_with_count() -> None:
    up = _upload(2, timing=TransferTiming(denied_backoff_s=(0.5, 1.0)))
    up.start(0.0)
    assert up.on_message(m.MissionAck(1, 191, MissionResult.DENIED), 0.1) == []
    assert up.deadline_s == pytest.approx(0.6) and not up.finished
    assert up.on_timeout(0.6) == [m.MissionCount(1, 1, 2, 0, 0)]
    up.on_message(m.MissionAck(1, 191, MissionResult.DENIED), 0.7)
    assert up.deadline_s == pytest.approx(1.7)
    up.on_timeout(1.7)
    up.on_message(m.MissionAck(1, 191, MissionResult.DENIED), 1.8)
    assert up.error is not None and up.error.result == MissionResult.DENIED
    assert "denied 3 times" in str(up.error)


def test_upload_error_before_any_request_backs_off_like_denied() -> None:
    """MAV_MISSION_ERROR as the answer to MISSION_COUNT: PX4 busy with a transfer, or a late
    answer to a stray item of an earlier transfer (real ArduPilot answers one with ERROR)."""
    up = _upload(2, timing=TransferTiming(denied_backoff_s=(0.5,)))
    up.start(0.0)
    assert up.on_message(m.MissionAck(1, 191, MissionResult.ERROR), 0.1) == []
    assert not up.finished and up.deadline_s == pytest.approx(0.6)
    assert up.on_timeout(0.6) == [m.MissionCount(1, 1, 2, 0, 0)]
    up.on_message(m.MissionAck(1, 191, MissionResult.ERROR), 0.7)
    assert up.error is not None and up.error.result == MissionResult.ERROR
    assert "refused at MISSION_COUNT (2 items) 2 times" in str(up.error), up.error


def test_upload_error_after_a_request_is_a_rejection() -> None:
    up = _upload(2)
    up.start(0.0)
    up.on_message(m.MissionRequestInt(1, 191, 0), 0.1)
    up.on_message(m.MissionAck(1, 191, MissionResult.ERROR), 0.2)
    assert up.error is not None and up.denied == 0
    assert "rejected the mission upload at item 0" in str(up.error), up.error


def test_download_error_before_the_count_backs_off() -> None:
    dl = DownloadMachine(target=VEHICLE, own=OWN, timing=TransferTiming(denied_backoff_s=(0.5,)))
    dl.start(0.0)
    assert dl.on_message(m.MissionAck(1, 191, MissionResult.ERROR), 0.1) == []
    assert dl.on_timeout(0.6) == [m.MissionRequestList(1, 1, 0)]
    assert [type(x) for x in dl.on_message(m.MissionCount(1, 191, 0), 0.7)] == [m.MissionAck]
    assert dl.succeeded and dl.denied == 1


def test_upload_invalid_sequence_is_not_fatal() -> None:
    up = _upload(2)
    up.start(0.0)
    up.on_message(m.MissionRequest(1, 191, 0), 0.0)
    assert up.on_message(m.MissionAck(1, 191, MissionResult.INVALID_SEQUENCE), 0.1) == []
    assert not up.finished
    up.on_message(m.MissionRequest(1, 191, 1), 0.2)
    up.on_message(m.MissionAck(1, 191, 0), 0.3)
    assert up.succeeded


@pytest.mark.parametrize("code", [c for c in MissionResult
                                  if c not in (MissionResult.ACCEPTED, MissionResult.DENIED,
                                               MissionResult.INVALID_SEQUENCE)])
def test_upload_error_ack_fails_with_the_result_named(code: MissionResult) -> None:
    up = _upload(3)
    up.start(0.0)
    up.on_message(m.MissionRequestInt(1, 191, 0), 0.0)
    up.on_message(m.MissionRequestInt(1, 191, 1), 0.0)
    up.on_message(m.MissionAck(1, 191, code), 0.1)
    assert up.error is not None and up.error.result == code
    assert str(up.error) == (f"vehicle rejected the mission upload at item 1 (command 16): "
                             f"{code.describe()}")


def test_upload_error_ack_on_count_names_the_count() -> None:
    up = _upload(800)
    up.start(0.0)
    up.on_message(m.MissionAck(1, 191, MissionResult.NO_SPACE), 0.1)
    assert up.error is not None
    assert str(up.error) == ("vehicle rejected the mission upload at MISSION_COUNT (800 items): "
                             "MAV_MISSION_NO_SPACE (4): mission items exceed storage space")


def test_upload_ignores_a_stale_accepted_ack_before_the_last_item() -> None:
    up = _upload(3)
    up.start(0.0)
    up.on_message(m.MissionAck(1, 191, 0), 0.0)
    assert not up.finished
    up.on_message(m.MissionRequestInt(1, 191, 0), 0.1)
    up.on_message(m.MissionAck(1, 191, 0), 0.1)
    assert not up.finished


def test_upload_of_zero_items_is_a_clear_and_finishes_on_ack() -> None:
    up = _upload(0)
    assert up.start(0.0) == [m.MissionCount(1, 1, 0, 0, 0)]
    up.on_message(m.MissionAck(1, 191, 0), 0.1)
    assert up.succeeded


def test_every_mission_result_has_a_description() -> None:
    assert len(MissionResult) == 16
    texts = {c.describe() for c in MissionResult}
    assert len(texts) == 16
    assert MissionResult.describe_code(99) == "unknown MAV_MISSION_RESULT 99"


# -- download -----------------------------------------------------------------------------
def test_download_flow_requests_each_item_and_acks() -> None:
    dl = DownloadMachine(target=VEHICLE, own=OWN, mission_type=1)
    assert dl.start(0.0) == [m.MissionRequestList(1, 1, 1)]
    out = dl.on_message(m.MissionCount(1, 191, 2, 1), 0.1)
    assert out == [m.MissionRequestInt(1, 1, 0, 1)]
    fence = _items(2, mission_type=1)
    out = dl.on_message(m.MissionItemInt.addressed(fence[0], 1, 191), 0.2)
    assert out == [m.MissionRequestInt(1, 1, 1, 1)]
    # a duplicate of item 0 is ignored
    assert dl.on_message(m.MissionItemInt.addressed(fence[0], 1, 191), 0.2) == []
    out = dl.on_message(m.MissionItemInt.addressed(fence[1], 1, 191), 0.3)
    assert out == [m.MissionAck(1, 1, 0, 1)]
    assert dl.succeeded and dl.items == tuple(fence)


def test_download_ignores_other_mission_types_and_targets() -> None:
    dl = DownloadMachine(target=VEHICLE, own=OWN)
    dl.start(0.0)
    assert dl.on_message(m.MissionCount(1, 191, 2, 1), 0.1) == []
    assert dl.on_message(m.MissionCount(1, 190, 2, 0), 0.1) == []
    assert dl.count == -1


def test_download_retries_lost_item_requests() -> None:
    dl = DownloadMachine(target=VEHICLE, own=OWN)
    dl.start(0.0)
    assert dl.on_timeout(1.5) == [m.MissionRequestList(1, 1, 0)]
    dl.on_message(m.MissionCount(1, 191, 1), 1.6)
    assert dl.on_timeout(1.85) == [m.MissionRequestInt(1, 1, 0, 0)]
    assert dl.resends == 2


def test_download_times_out_naming_the_item() -> None:
    dl = DownloadMachine(target=VEHICLE, own=OWN)
    dl.start(0.0)
    dl.on_message(m.MissionCount(1, 191, 4), 0.0)
    for k in range(6):
        dl.on_timeout(0.25 * (k + 1))
    assert dl.error is not None
    assert str(dl.error) == ("no MISSION_ITEM_INT seq 0 of 4 (mission download) within 1.50 s "
                             "(5 retries)")


def test_download_error_ack_fails() -> None:
    dl = DownloadMachine(target=VEHICLE, own=OWN)
    dl.start(0.0)
    dl.on_message(m.MissionAck(1, 191, MissionResult.OPERATION_CANCELLED), 0.1)
    assert dl.error is not None and dl.error.result == 15
