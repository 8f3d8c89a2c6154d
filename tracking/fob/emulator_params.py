"""The emulated device's EXAMINE / CHANGE VALUE parameters (:data:`examine.PARAMETERS`).

Functions of the :class:`~arreg.tracking.fob.emulator.FobEmulator` state: replies are plain
bytes, words low byte first; unknown or read-only parameters set error code 6. XYZ
REFERENCE FRAME (17), ANGLE ALIGN2 (23) and REFERENCE FRAME2 (24) are the bird's output
frames (:mod:`arreg.tracking.fob.output_frames`). Parameters with no effect on the simulated
measurement (filters, data ready, error mask, line frequency, FBB delay and
configuration ...) keep what CHANGE sent and EXAMINE returns it (zeros before).
"""
from __future__ import annotations

from arreg.tracking.fob import commands as cmd
from arreg.tracking.fob import examine as ex
from arreg.tracking.fob.units import Unit


def examine_reply(emu, unit: Unit, number: int) -> bytes | None:
    """EXAMINE VALUE reply of ``unit`` for parameter ``number`` (None: unknown, error 6 set)."""
    if number not in ex.PARAMETERS:
        emu.error_code = 6
        return None
    master = unit.address == emu.master
    if number == 0:
        return ex.BirdStatus(master, unit.address in emu.configured, emu.error_code != 0,
                             emu.running(unit.address), emu.asleep, unit.format,
                             emu.streaming == unit.address, emu.crt_sync not in (0, 255)).to_reply()
    if number == 1:
        return bytes(emu.config.revision)
    if number == 2:
        return ex.to_reply_word(emu.config.crystal_mhz)
    if number == 3:
        return ex.to_reply_word(0 if emu.config.ert else unit.position_scaling)  # ERT: answers 36 in
    if number == 6:
        return ex.to_reply_word(emu.rate_count)
    if number == 7:
        return ex.to_reply_word(int(round(emu.measurement_rate_hz * 256)))
    if number == 10:
        code, emu.error_code = emu.error_code, 0
        return bytes([code])
    if number == 15:
        return unit.model_id.ljust(10).encode("ascii")
    if number == 16:
        return bytes([emu.error_code, 0])
    if number == 19:
        return bytes([cmd.ADDRESSING_MODES[emu.config.addressing]])
    if number == 21:
        return bytes([unit.address])
    if number == 22:
        return unit.hemisphere
    if number == 29:
        return bytes([emu.report_every])
    if number == 35:
        return bytes([int(emu.group)])
    if number == 36:
        return flock_status(emu)
    frames = emu.frames[unit.address]
    if number == 17:
        return bytes([int(frames.xyz_reference)])
    if number == 23:
        return frames.align_words
    if number == 24:
        return frames.reference_words
    if number in (25, 26, 27):  # serial numbers of the unit, sensor, transmitter: made up per address
        return ex.to_reply_word(1000 * (number - 24) + unit.address)
    if number == 50:
        return auto_config_reply(emu)
    return unit.stored.get(_stored_key(number), bytes(ex.reply_length(number, emu.config.addressing)))


def _stored_key(number: int) -> str:
    return f"parameter {number}"


def auto_config_reply(emu) -> bytes:
    """EXAMINE 50: configuration mode, then bit masks of configured devices and dependents.

    Normal addressing: 1 + 2 + 2 bytes. The 7-byte reply beyond 14 addresses (CBIRD) has no
    documented layout in the sources found: here the mask is 4 bytes and 2 zero bytes follow.
    """
    mask = sum(1 << a for a in emu.configured)
    if emu.config.addressing == "normal":
        return bytes([0]) + ex.to_reply_word(mask) + ex.to_reply_word(0)
    return bytes([0]) + (mask & 0xFFFFFFFF).to_bytes(4, "little") + bytes(2)


def flock_status(emu) -> bytes:
    """EXAMINE 36: one byte per FBB address."""
    out = bytearray(ex.FLOCK_STATUS_LEN[emu.config.addressing])
    for a, u in emu.units.items():
        if a == 0:
            continue
        s = ex.UnitStatus(a, True, emu.running(a), u.has_sensor, u.ert, int(u.transmitter))
        out[a - 1] = s.to_byte()
    return bytes(out)


def apply_change(emu, unit: Unit, number: int, data: bytes) -> None:
    """CHANGE VALUE of parameter ``number`` on ``unit`` (data already of the right length)."""
    if number == 3:
        if not emu.config.ert:  # an ERT system ignores position scaling
            unit.position_scaling = ex.word(data) & 1
    elif number == 6:
        count = ex.word(data)
        if not 20 <= ex.measurement_rate_hz(max(count, 1), emu.config.crystal_mhz) <= 144:
            emu.error_code = 6
        else:
            emu.rate_count = count
    elif number == 7:
        rate = ex.word(data) / 256.0
        if not 20 <= rate <= 144:
            emu.error_code = 6
        else:
            emu.rate_count = ex.count_for_rate(rate, emu.config.crystal_mhz)
    elif number == 22:
        if data in cmd.HEMISPHERE_OF_CODE:
            unit.hemisphere = data
        else:
            emu.error_code = 6
    elif number == 29:
        emu.report_every = max(1, data[0])
    elif number == 35:
        emu.group = bool(data[0])
    elif number == 50:
        auto_config(emu, data[0])
    elif number == 17:
        emu.frames[unit.address].xyz_reference = bool(data[0])
    elif number == 23:
        emu.frames[unit.address].align_words = bytes(data)
    elif number == 24:
        emu.frames[unit.address].reference_words = bytes(data)
    else:
        unit.stored[_stored_key(number)] = bytes(data)


def auto_config(emu, n_units: int) -> None:
    """FBB AUTO-CONFIGURATION: the first ``n_units`` addresses run; too many is error 13."""
    addresses = sorted(a for a in emu.units if a)
    if emu.config.is_standalone or n_units < 1 or n_units > len(addresses):
        emu.error_code = 13 if n_units > len(addresses) else 6
        return
    emu.configured = set(addresses[:n_units])
    emu.asleep = False
