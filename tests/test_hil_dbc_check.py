"""A DBC the bridge is given is checked signal by signal (cosim.hil.dbc.check_dbc): cantools
parses a message whose signal lines were lost without complaint (the message then simply has
fewer signals), and the codecs would then decode the wrong bytes or fail mid-run. Every DBC
with one signal line dropped, and every cut of the reference file, is refused or reported
before anything runs (a cut file also loses the CAN FD attribute at its end, which the length
check already caught; a dropped line keeps it)."""

from __future__ import annotations

import cantools
import pytest

pytest.importorskip("can")  # the HIL package is the `links` extra

from cosim.hil.dbc import DEFAULT_DBC, REQUIRED, _layout, check_dbc  # noqa: E402

TEXT = DEFAULT_DBC.read_text()


def frames(db) -> dict:
    names = {m.name: m for m in db.messages}
    return {n: _layout(names[n]) if n in names else None for n in REQUIRED}


WHOLE = frames(cantools.database.load_string(TEXT, database_format="dbc", strict=True))


def test_every_cut_of_the_reference_dbc_is_refused_or_describes_the_same_frames():
    outcomes = {"parse error": 0, "reported": 0, "same frames": 0}
    silent = []
    for n in range(len(TEXT)):
        try:
            db = cantools.database.load_string(TEXT[:n], database_format="dbc", strict=True)
        except Exception:  # noqa: BLE001 - any parse failure is a refusal
            outcomes["parse error"] += 1
            continue
        if check_dbc(db):
            outcomes["reported"] += 1
        elif frames(db) == WHOLE:
            outcomes["same frames"] += 1
        else:
            silent.append(n)
    assert silent == [], f"cuts accepted with other frames at offsets {silent[:10]}"
    # the check is what catches most cuts cantools accepts (not the parser)
    assert outcomes["reported"] > 100 and outcomes["same frames"] > 0, outcomes


def test_every_signal_line_dropped_is_refused_or_reported():
    lines = TEXT.split("\n")
    dropped = [i for i, line in enumerate(lines) if line.startswith(" SG_ ")]
    assert len(dropped) > 30
    silent = []
    for i in dropped:
        text = "\n".join(lines[:i] + lines[i + 1 :])
        try:
            db = cantools.database.load_string(text, database_format="dbc", strict=True)
        except Exception:  # noqa: BLE001 - e.g. a float signal's SIG_VALTYPE_ now dangles
            continue
        if not check_dbc(db):
            silent.append(lines[i].strip())
    assert silent == [], f"accepted without: {silent}"


@pytest.mark.parametrize(
    "line, edit, expected",
    [
        (" SG_ Y : 36|28@1-", " SG_ Y : 37|27@1-", "POSE_P1: signals Y is (start"),
        (" SG_ X : 8|28@1-", " SG_ XX : 8|28@1-", "POSE_P1: signals X missing; XX unexpected"),
        (" SG_ STATUS : 8|8@1+", " SG_ STATE : 8|8@1+", "FEEDBACK: signal(s) STATUS missing"),
        (
            ' SG_ CRC : 48|16@1+ (1,0) [0|65535] "" ECU',
            ' SG_ CRC : 40|16@1+ (1,0) [0|65535] "" ECU',
            "COMMAND: CRC at bit 40 (16 bits), expected bit 48",
        ),
    ],
)
def test_a_moved_or_renamed_signal_is_reported_by_name(tmp_path, line, edit, expected):
    assert line in TEXT
    text = TEXT.replace(line, edit, 1)
    db = cantools.database.load_string(text, database_format="dbc", strict=False)  # overlaps
    problems = check_dbc(db)
    assert any(expected in p for p in problems), problems


def test_the_reference_dbc_fits():
    assert check_dbc(cantools.database.load_file(str(DEFAULT_DBC), strict=True)) == []
