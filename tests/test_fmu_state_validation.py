"""Serialized FMU states are validated before use: a CRC-32 over the bytes and a range check of every field.

Both standards share the serialized format and its checks (``fmu/c/fmu_state.c``), so every test runs on the FMI 2.0 FMU and
on the FMI 3.0 variant. The field tests change one field and re-seal the CRC (zlib's crc32, the same polynomial), so it is
the range check that must refuse them; the field offsets come from a probe compiled against the FMU's own sources
(offsetof(InstanceState, ...) of ``fmu_instance.h``, the same struct in both), so the test follows the struct layout
whatever it becomes.
"""

from __future__ import annotations

import struct
import subprocess
import zlib

import numpy as np
import pytest
from controller_fmu import ControllerFmu
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import fmi2Error
from replay import Fmu3

from fmu.build import find_c_compiler
from model.signals import OUTPUTS

HEADER = 8 + 64  # magic, GUID
NAN, INF = float("nan"), float("inf")

# (field of InstanceState, C type, bad value)
FIELDS: list[tuple[str, str, float]] = [
    ("machine", "int", -1),
    ("machine", "int", 0),
    ("machine", "int", 3),
    ("clock.start_time", "double", NAN),
    ("clock.k", "long long", -1),
    ("clock.m", "int", 5),
    ("clock.n_sub", "int", 0),
    ("outputs_valid", "int", 2),
    ("multi_step_warned", "int", 7),
    ("clock.last_point", "double", INF),
    ("clock.last_step", "double", -0.01),
    ("have_good_sample", "int", -1),
    ("good_time", "double", NAN),
    ("data.params.T", "double", 0.0),
    ("data.params.K[1][3]", "double", 1e16),  # past PARAMETER_RANGES["K"] (1e15)
    ("data.params.sigma_r", "double", 1e-170),
    ("data.params.sigma_r", "double", 160.0),  # in its own range but 2 sigma_r above pi / T
    ("data.params.k1[0]", "double", INF),
    ("data.params.k2[2]", "double", -1.0),
    ("data.params.internal_model", "int", 2),
    ("data.params.rot_ratio[2]", "double", 0.0),
    ("data.params.rot_K[0][0]", "double", NAN),
    ("data.params.ff_damping", "double", -1.0),
    ("data.params.base_twist_source", "int", -1),
    ("data.params.ff_cylinder_mass", "double", -1.0),
    ("data.params.ff_piston_mass", "double", NAN),
    ("data.params.ff_cylinder_com_from_base[2]", "double", -0.5),
    ("data.params.ff_piston_com_from_top[5]", "double", INF),
    ("data.params.m_design", "double", 1e308),
    ("data.params.g", "double", -9.81),
    ("data.params.gravity_feedforward", "int", 5),
    ("data.params.f_max", "double", 0.0),
    ("data.params.cond_max", "double", 0.5),
    ("data.params.anchor_top[2][1]", "double", 1e3),
    ("data.params.anchor_base[5][2]", "double", NAN),
    ("data.inputs.top_p[0]", "double", NAN),
    ("data.inputs.base_q[3]", "double", INF),
    ("data.inputs.ref_p[1]", "double", NAN),
    ("data.outputs.f[2]", "double", NAN),
    ("data.outputs.u_tau[0]", "double", INF),
    ("data.state.x[3]", "double", NAN),
    ("data.state.x_rot[1][2]", "double", INF),
    ("data.state.prev_base_p[0]", "double", NAN),
    ("data.state.prev_base_q[1]", "double", NAN),
    ("data.state.prev_base_valid", "int", 2),
    ("data.sample.e[0]", "double", NAN),
    ("data.sample.e_rot[2]", "double", INF),
    ("data.sample.base_p[1]", "double", NAN),
    ("data.sample.base_q[0]", "double", NAN),
    ("data.sample.ldot_B[4]", "double", NAN),
    ("data.sample.saturated", "int", 2),
    ("data.sample.scale", "double", -1.0),
    ("data.sample.worst_leg", "int", 6),
    ("data.sample.cond", "double", NAN),
    ("data.sample.norm_top_q", "double", INF),
    ("data.sample_time", "double", NAN),
    ("data.saturation_active", "int", 3),
    ("data.saturated_samples", "long long", -1),
    ("data.sample.e_rot[0]", "double", 1.5),  # a unit quaternion's component
    ("data.sample.norm_top_q", "double", 2.0),  # beyond the renormalisation tolerance
    ("data.state.prev_base_q[3]", "double", -1.01),
    ("good_time", "double", 1e6),  # a good sample after the clock's time
    ("clock.m", "int", -3),
    ("data.params.adapt", "int", 2),
    ("data.params.adapt_gain", "double", -1.0),
    ("data.params.adapt_min_ratio", "double", 0.0),
    ("data.state.adapt_dr[0]", "double", 3.5),  # in the field list's range, past adapt.max_ratio - 1 = 3
    ("data.state.adapt_dr[1]", "double", NAN),
    ("data.state.adapt_lp[2][5][1]", "double", INF),
    ("data.state.adapt_power[0]", "double", -1.0),
    ("data.state.adapt_phi0[1][3]", "double", NAN),
    ("data.state.adapt_primed", "int", 2),
    ("data.sample.adapt_phi[1][2]", "double", NAN),
    ("data.sample.adapt_fb[4]", "double", INF),
    ("data.state.deck_q[0]", "double", 0.5),  # in the field list's range, not a unit quaternion (nor zero)
    ("data.sample.deck_q_next[2]", "double", 0.9),
    ("data.params.rot_schedule_ratio[3]", "double", 0.5),  # the schedule's nodes no longer ascending
]
# every counter at its largest value (sealed by the CRC): each refused before a doStep could overflow it
LARGEST = 2**63 - 1
COUNTERS: list[tuple[str, str, float]] = [
    ("clock.k", "long long", LARGEST),
    ("data.saturated_samples", "long long", LARGEST),
    ("clock.m", "int", 2**31 - 1),
    ("clock.n_sub", "int", 2**31 - 1),
    ("data.sample.worst_leg", "int", 2**31 - 1),
    ("machine", "int", 2**31 - 1),
]
FIELDS += COUNTERS
_FORMAT = {"double": "d", "int": "i", "long long": "q"}
CLOCK_CAP = 2**52  # SAMPLE_CLOCK_MAX_K and MODEL_MAX_COUNT

_PROBE = r"""
#include <stdio.h>
#include "fmu_instance.h"
int main(void) {
%s
    return 0;
}
"""


@pytest.fixture(scope="module")
def offsets(built_fmu, tmp_path_factory) -> dict[str, int]:
    """offsetof(InstanceState, field) for every field of FIELDS, from the FMU's own sources."""
    root = tmp_path_factory.mktemp("probe")
    names = sorted({name for name, _, _ in FIELDS})
    lines = "\n".join(f'    printf("%s %%zu\\n", offsetof(InstanceState, {name}));' % name for name in names)
    (root / "probe.c").write_text(_PROBE % lines)
    sources = built_fmu.unzipdir / "sources"
    exe = root / "probe"
    cmd = [find_c_compiler(), "-std=c99", f"-I{sources}", str(root / "probe.c"), "-o", str(exe)]
    subprocess.run(cmd, check=True, capture_output=True, text=True)
    out = subprocess.run([str(exe)], check=True, capture_output=True, text=True).stdout
    return {name: int(offset) for name, offset in (line.split() for line in out.splitlines())}


def _sealed(blob: bytes) -> bytes:
    """blob with its trailing CRC-32 recomputed over everything before it."""
    return blob[:-4] + struct.pack("<I", zlib.crc32(blob[:-4]))


class _Fmi2:
    """The FMI 2.0 FMU's side of the tests."""

    deserialize = "fmi2DeSerializeFMUstate"

    def __init__(self, built_fmu, built_fmu3) -> None:
        self.built = built_fmu

    def blob(self) -> bytes:
        fmu = ControllerFmu(self.built, "source").start(parameters=PARAMETERS)
        for k in range(5):
            fmu.set({"ref.p[1]": 0.3 + 1e-3 * k, "base.p[3]": 1e-3 * k})
            fmu.all_outputs()
            fmu.step(k * fmu.T, fmu.T)
        state = fmu.slave.getFMUstate()
        data = bytes(fmu.slave.serializeFMUstate(state))
        fmu.slave.freeFMUstate(state)
        fmu.free()
        return data

    def target(self, name: str):
        return ControllerFmu(self.built, name)

    def load(self, target, data: bytes):
        return target.slave.deSerializeFMUstate(data)

    def errors(self, target) -> list[str]:
        return target.log.messages("logStatusError")

    def restore_and_step(self, target, data: bytes) -> np.ndarray:
        state = self.load(target, data)
        target.slave.setFMUstate(state)
        target.step(5 * target.T, target.T)
        target.slave.freeFMUstate(state)
        return target.all_outputs()


class _Fmi3:
    """The FMI 3.0 variant's side of the tests (arrays set whole, ``Fmu3`` of tests/replay.py)."""

    deserialize = "fmi3DeserializeFMUState"

    def __init__(self, built_fmu, built_fmu3) -> None:
        self.built3 = built_fmu3

    def _set(self, fmu: Fmu3, values: dict) -> None:
        for name, vals in fmu.arrays_for(values).items():
            fmu.slave.setFloat64([fmu.vars[name].valueReference], vals)

    def _outputs(self, fmu: Fmu3) -> np.ndarray:
        return np.array(fmu.slave.getFloat64([fmu.vars[g.name].valueReference for g in OUTPUTS], sum(g.size for g in OUTPUTS)))

    def blob(self) -> bytes:
        fmu = Fmu3(*self.built3, name="source").start(PARAMETERS)
        T = 0.01
        for k in range(5):
            self._set(fmu, {"ref.p[1]": 0.3 + 1e-3 * k, "base.p[3]": 1e-3 * k})
            self._outputs(fmu)
            fmu.slave.doStep(k * T, T)
        state = fmu.slave.getFMUState()
        data = bytes(fmu.slave.serializeFMUState(state))
        fmu.slave.freeFMUState(state)
        fmu.free()
        return data

    def target(self, name: str):
        return Fmu3(*self.built3, name=name)

    def load(self, target, data: bytes):
        return target.slave.deserializeFMUState(data)

    def errors(self, target) -> list[str]:
        return target.logged("logStatusError")

    def restore_and_step(self, target, data: bytes) -> np.ndarray:
        state = self.load(target, data)
        target.slave.setFMUState(state)
        target.slave.doStep(5 * 0.01, 0.01)
        target.slave.freeFMUState(state)
        return self._outputs(target)


PARAMETERS = {"ff.damping": 5.0, "base_twist_source": 1}


@pytest.fixture(params=[_Fmi2, _Fmi3], ids=["fmi2", "fmi3"])
def side(request, built_fmu, built_fmu3):
    return request.param(built_fmu, built_fmu3)


@pytest.fixture
def blob(side):
    """A serialized state after a few samples with moving inputs (every field in use), from its own instance."""
    return side.blob()


def _refused(side, data: bytes) -> str:
    target = side.target("target")
    with pytest.raises(FMICallException) as info:
        side.load(target, data)
    assert info.value.status == fmi2Error
    message = side.errors(target)[-1]
    target.free()
    return message


def test_the_intact_state_is_accepted_and_the_resealed_copy_too(side, blob):
    """Control for the tests below: the blob, and the blob re-sealed by zlib.crc32, restore and run."""
    assert _sealed(blob) == blob
    target = side.target("target")
    assert np.all(np.isfinite(side.restore_and_step(target, blob)))
    target.free()


def test_random_byte_changes_are_refused(side, blob):
    """300 random single-byte changes anywhere: every one refused (CRC-32 detects every change of one byte)."""
    rng = np.random.default_rng(3)
    target = side.target("flips")
    for _ in range(300):
        data = bytearray(blob)
        i = int(rng.integers(len(data)))
        data[i] ^= int(rng.integers(1, 256))
        with pytest.raises(FMICallException):
            side.load(target, bytes(data))
        message = side.errors(target)[-1]
        # the magic and the GUID are compared first; everything else (GUID padding included) by the CRC
        assert "checksum mismatch" in message or (i < HEADER and "not a state of this FMU" in message), (i, message)
        target.slave.reset()  # leave the error state
    target.free()


@pytest.mark.parametrize(("field", "ctype", "value"), FIELDS, ids=[f"{f}={v}" for f, _, v in FIELDS])
def test_each_field_out_of_range_is_refused(side, blob, offsets, field, ctype, value):
    """One field out of range, CRC re-sealed: refused, the message says the state is corrupt or names the variable."""
    data = bytearray(blob)
    fmt = "<" + _FORMAT[ctype]
    at = HEADER + offsets[field]
    data[at : at + struct.calcsize(fmt)] = struct.pack(fmt, int(value) if ctype != "double" else value)
    message = _refused(side, _sealed(bytes(data)))
    assert message.startswith(f"{side.deserialize}: ")
    assert "corrupt state" in message or " must be " in message, message


def _with(blob: bytes, offsets: dict[str, int], values: dict[str, tuple[str, float]]) -> bytes:
    data = bytearray(blob)
    for field, (ctype, value) in values.items():
        fmt = "<" + _FORMAT[ctype]
        at = HEADER + offsets[field]
        data[at : at + struct.calcsize(fmt)] = struct.pack(fmt, int(value) if ctype != "double" else value)
    return _sealed(bytes(data))


@pytest.mark.parametrize(("field", "ctype", "value"), COUNTERS, ids=[f for f, _, _ in COUNTERS])
def test_each_counter_at_its_largest_value_is_refused_with_a_message(side, blob, offsets, field, ctype, value):
    """A counter or index at the largest value its C type holds (CRC re-sealed) is refused, the message naming the field."""
    message = _refused(side, _with(blob, offsets, {field: (ctype, value)}))
    assert "corrupt state" in message and field.split(".")[-1] in message, message


def test_the_clock_at_its_last_instant_is_accepted_and_the_next_step_refused_without_overflow(side, blob, offsets):
    """k at the cap 2^52 (and the saturation counter at its cap) restores, and the step that would pass the clock's last
    instant is refused with an error naming it (the counter arithmetic never overflows); one period before the cap the step runs."""
    T = 0.01
    for k, ok in ((CLOCK_CAP - 1, True), (CLOCK_CAP, False)):
        t = k * T  # the master's time, consistent with the clock: previous point + previous step
        values = {"clock.k": ("long long", k), "data.saturated_samples": ("long long", CLOCK_CAP)}
        values |= {"clock.start_time": ("double", 0.0), "clock.last_point": ("double", t - T), "clock.last_step": ("double", T)}
        target = side.target("at-cap")
        state = side.load(target, _with(blob, offsets, values))
        setter = target.slave.setFMUstate if side.deserialize.startswith("fmi2") else target.slave.setFMUState
        setter(state)
        if ok:
            target.slave.doStep(t, T)
        else:
            with pytest.raises(FMICallException) as info:
                target.slave.doStep(t, T)
            assert info.value.status == fmi2Error
            message = side.errors(target)[-1]
            assert "last sample instant" in message and str(CLOCK_CAP) in message, message
        target.free()
