"""Writing a :class:`~vibelab.recording.Recording` as a TDMS file that reads back exactly.

References
----------
.. [1] National Instruments, "TDMS File Format Internal Structure",
   https://www.ni.com/en/support/documentation/supplemental/07/tdms-file-format-internal-structure.html
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ...recording import Recording
from .._common import (
    READER_KEYS,
    atomic_output,
    check_target,
    is_scalar_property,
    iso_to_ns,
    ns_to_tdms_timestamp,
    to_json,
)
from .metadata import _FS_PROPERTY, _HISTORY_PROPERTY, _JSON_KEYS_PROPERTY, _META_PREFIX

__all__ = ["write_tdms"]

# Channel properties that describe the stored data and are re-made on writing.
_WAVEFORM_PROPS = ("wf_increment", "wf_start_offset", "wf_start_time", "wf_samples",
                   "unit_string", "NI_UnitDescription", "NI_Scaling_Status")


# ============================================================================ writing
def _property_value(value):
    """A value a TDMS property can hold: scalars as they are, anything else as JSON."""
    if is_scalar_property(value):
        if isinstance(value, int) and not isinstance(value, bool) and not (
                -(2**63) <= value < 2**63):
            return to_json(value)
        return value
    if isinstance(value, np.generic):
        return value.item()
    return to_json(value)


def _is_scaling(key) -> bool:
    """An NI scaling property: the data is written scaled, so none may be written with it
    (nptdms looks for scaling on the channel, then the group, then the file)."""
    k = str(key)
    return k.startswith("NI_Scale") or k in ("NI_Number_Of_Scales", "NI_Scaling_Status")


def write_tdms(rec: Recording, path, *, segment_samples: int = 1 << 20) -> Path:
    """Write a Recording to a TDMS file (atomically), readable back exactly.

    Layout: one group (``rec.meta["group"]`` or ``"data"``), one float64 channel per
    Recording channel, with ``wf_increment = 1 / fs``, ``wf_start_offset = t0``,
    ``wf_samples``, ``unit_string`` and ``wf_start_time`` (from ``meta["start_time"]``).
    The group property ``vibelab.fs_hz`` keeps ``fs`` exactly (``1 / (1 / fs)`` is not
    always ``fs`` in floating point). ``meta["file_properties"]``,
    ``["group_properties"]`` and ``["channel_properties"]`` become the file's, the
    group's and the channels' properties (scaling properties are dropped: the data
    is written scaled). Every other ``meta`` key ``k`` becomes the file property
    ``meta.k`` (JSON text for values that are not str/bool/int/float; the keys are
    listed in ``vibelab.json_meta_keys``), and ``history`` goes in ``vibelab.history``.

    Parameters
    ----------
    rec : Recording
    path : str or os.PathLike
        The ``.tdms`` file to write; never the file ``rec`` was read from.
    segment_samples : int
        Samples per channel per segment (bounds the memory of writing).

    Returns
    -------
    pathlib.Path
    """
    from nptdms import ChannelObject, GroupObject, RootObject, TdmsWriter

    path = Path(path)
    check_target(rec, path)
    meta = rec.meta
    group = meta.get("group") or "data"
    if not isinstance(group, str):
        group = str(group)
    root_props = {str(k): _property_value(v)
                  for k, v in dict(meta.get("file_properties") or {}).items()
                  if not _is_scaling(k)}
    json_keys = []
    for k, v in meta.items():
        if k in READER_KEYS:
            continue
        value = _property_value(v)
        if not is_scalar_property(v) or (isinstance(value, str) and not isinstance(v, str)):
            json_keys.append(k)
        root_props[_META_PREFIX + str(k)] = value
    root_props[_JSON_KEYS_PROPERTY] = to_json(json_keys)
    root_props[_HISTORY_PROPERTY] = to_json(list(rec.history))
    group_props = {str(k): _property_value(v)
                   for k, v in dict(meta.get("group_properties") or {}).items()
                   if not str(k).startswith("vibelab.") and not _is_scaling(k)}
    group_props[_FS_PROPERTY] = float(rec.fs)
    start = meta.get("start_time")
    start_ts = None if start is None else ns_to_tdms_timestamp(iso_to_ns(start, path=path))
    chan_meta = dict(meta.get("channel_properties") or {})
    sources = dict(meta.get("channel_sources") or {})
    n = rec.n_samples
    chan_props = []
    for name, unit in zip(rec.channels, rec.units, strict=True):
        own = chan_meta.get(name)
        if own is None and name in sources:
            own = chan_meta.get(str(sources[name]).rsplit("/", 1)[-1])
        props = {str(k): _property_value(v) for k, v in dict(own or {}).items()
                 if k not in _WAVEFORM_PROPS and not _is_scaling(k)}
        props.update({
            "wf_increment": 1.0 / rec.fs,
            "wf_start_offset": float(rec.t0),
            "wf_samples": n,
            "unit_string": unit,
        })
        if start_ts is not None:
            props["wf_start_time"] = start_ts
        chan_props.append(props)
    step = max(1, int(segment_samples))
    with atomic_output(path, "wb") as fh, TdmsWriter(fh) as writer:
        first = True
        for a in range(0, max(n, 1), step):
            b = min(n, a + step)
            objects = []
            if first:
                objects.append(RootObject(root_props))
                objects.append(GroupObject(group, group_props))
            for j, name in enumerate(rec.channels):
                block = np.ascontiguousarray(rec.data[a:b, j])
                objects.append(ChannelObject(group, name, block,
                                             chan_props[j] if first else None))
            writer.write_segment(objects)
            first = False
    return path
