"""Python values to and from the API's messages, by their descriptors (no field is listed by
hand here): a spec given as a dict of proto field names, nested as in the message or as
dotted paths ('shear.stop_strain'), checked before anything is sent.

Rules: a key is a field's proto name (its JSON camelCase name is accepted too); None leaves a
field unset (the study's default); an enum takes its proto name ('RESTITUTION_LAW_OVERLAP_END'),
its short name in any case ('overlap_end', 'overlap-end') or its number; a pressure (a field
whose name ends in ``_pa``) takes a string with its unit ('40kPa', '250Pa', '0.4MPa') or a
number of Pa from 1 kPa (a bare 100 is refused with a hint: the command line's rule). 64-bit integers may be given as decimal strings (the JSON mapping's form). Every
bad key or value is reported, with its path, in one :class:`triax.errors.InvalidArgument`.
"""
import difflib
import math
import re

from google.protobuf import descriptor as _d
from google.protobuf import message as _message

from .errors import FieldViolation, InvalidArgument

_UNITS = {"pa": 1.0, "kpa": 1e3, "mpa": 1e6}
BARE_PRESSURE_MIN_PA = 1000.0  # as kBarePressureMinPa (src/triaxial/spec_fields.h)
_PRESSURE = re.compile(r"^\s*([+-]?(?:\d+\.?\d*|\.\d+)(?:[eE][+-]?\d+)?)\s*([A-Za-z]*)\s*$")

_INT_TYPES = (_d.FieldDescriptor.CPPTYPE_INT32, _d.FieldDescriptor.CPPTYPE_INT64,
              _d.FieldDescriptor.CPPTYPE_UINT32, _d.FieldDescriptor.CPPTYPE_UINT64)
_FLOAT_TYPES = (_d.FieldDescriptor.CPPTYPE_DOUBLE, _d.FieldDescriptor.CPPTYPE_FLOAT)


def parse_pressure(value, what="pressure"):
    """Pa from a number or a string with a unit: '40kPa', '0.25 kPa', '1e5Pa', '0.4MPa'.

    The command line's rule (src/triaxial/spec_fields.h): a number without a unit is Pa, but
    only from 1 kPa (or 0): 100 is refused with the hint '100kPa, or 100Pa if Pa is meant',
    so that a pressure meant in kPa cannot run at a thousandth of it unnoticed."""
    if isinstance(value, bool):
        raise ValueError("%r is not a pressure" % (value,))
    if isinstance(value, (int, float)) or hasattr(value, "__float__") and not isinstance(
            value, str):
        return _bare(float(value))
    if isinstance(value, str):
        m = _PRESSURE.match(value)
        if m:
            unit = m.group(2).lower()
            if not unit:
                return _bare(float(m.group(1)))
            if unit in _UNITS:
                return float(m.group(1)) * _UNITS[unit]
    raise ValueError("'%s' is not a pressure (a number of Pa, or with a unit: '40kPa', '1e5Pa', "
                     "'0.4MPa')" % (value,))


def _bare(pa):
    if math.isnan(pa) or math.isinf(pa):
        raise ValueError("%r is not a pressure" % pa)
    if pa != 0 and abs(pa) < BARE_PRESSURE_MIN_PA:
        raise ValueError("%g has no unit and would be %g Pa; write '%gkPa', or '%gPa' if Pa is "
                         "meant (a bare number is Pa only from %g Pa)" %
                         (pa, pa, pa, pa, BARE_PRESSURE_MIN_PA))
    return pa


def enum_value(enum_desc, value):
    """The number of an enum value given by name, short name (any case, '-' or '_') or number."""
    if isinstance(value, bool):
        raise ValueError("%r is not one of %s" % (value, enum_choices(enum_desc)))
    if isinstance(value, int):
        if value in enum_desc.values_by_number:
            return value
        raise ValueError("%d is not one of %s" % (value, enum_choices(enum_desc)))
    if isinstance(value, str):
        name = value.strip().upper().replace("-", "_")
        if name in enum_desc.values_by_name:
            return enum_desc.values_by_name[name].number
        prefix = _enum_prefix(enum_desc)
        if prefix + name in enum_desc.values_by_name:
            return enum_desc.values_by_name[prefix + name].number
    raise ValueError("%r is not one of %s" % (value, enum_choices(enum_desc)))


def _enum_prefix(enum_desc):
    # RestitutionLaw -> RESTITUTION_LAW_
    return re.sub(r"(?<!^)(?=[A-Z])", "_", enum_desc.name).upper() + "_"


def enum_choices(enum_desc):
    prefix = _enum_prefix(enum_desc)
    return ", ".join(v.name[len(prefix):].lower() if v.name.startswith(prefix) else v.name
                     for v in enum_desc.values if v.number != 0)


def enum_short(enum_desc, number):
    """'COMPLETED' for JOB_STATE_COMPLETED (the enum name without its prefix)."""
    name = enum_desc.values_by_number[number].name
    prefix = _enum_prefix(enum_desc)
    return name[len(prefix):] if name.startswith(prefix) else name


def _find_field(desc, key):
    f = desc.fields_by_name.get(key)
    if f is None:
        f = desc.fields_by_camelcase_name.get(key)
    return f


def _suggest(desc, key):
    close = difflib.get_close_matches(key, list(desc.fields_by_name), n=1, cutoff=0.6)
    return " (did you mean %s?)" % close[0] if close else ""


def _scalar(f, value, path):
    """The value to store in scalar field f, or raise ValueError."""
    t = f.cpp_type
    if t == _d.FieldDescriptor.CPPTYPE_ENUM:
        return enum_value(f.enum_type, value)
    if t == _d.FieldDescriptor.CPPTYPE_BOOL:
        if isinstance(value, bool):
            return value
        raise ValueError("%r is not true or false" % (value,))
    if t == _d.FieldDescriptor.CPPTYPE_STRING:
        if isinstance(value, str):
            return value
        raise ValueError("%r is not a string" % (value,))
    if t in _INT_TYPES:
        if isinstance(value, bool):
            raise ValueError("%r is not an integer" % (value,))
        if isinstance(value, str) and re.fullmatch(r"\s*[+-]?\d+\s*", value):
            return int(value)
        if isinstance(value, float) and value.is_integer():
            return int(value)
        if isinstance(value, int) or hasattr(value, "__index__"):
            return int(value)
        raise ValueError("%r is not an integer" % (value,))
    if t in _FLOAT_TYPES:
        if f.name.endswith("_pa"):
            return parse_pressure(value)
        if isinstance(value, bool) or not isinstance(value, (int, float)) and not hasattr(
                value, "__float__"):
            raise ValueError("%r is not a number" % (value,))
        return float(value)
    raise ValueError("unsupported field type")


def _fill(msg, d, path, errors):
    desc = msg.DESCRIPTOR
    if isinstance(d, _message.Message):
        if d.DESCRIPTOR.full_name != desc.full_name:
            errors.append(FieldViolation(path or desc.name, "a %s is not a %s" %
                                         (d.DESCRIPTOR.name, desc.name)))
        else:
            msg.MergeFrom(d)
        return
    if not isinstance(d, dict):
        errors.append(FieldViolation(path or desc.name, "%r is not a dict of %s fields" %
                                     (d, desc.name)))
        return
    for key, value in d.items():
        if not isinstance(key, str):
            errors.append(FieldViolation(path, "key %r is not a field name" % (key,)))
            continue
        if "." in key:  # a dotted path: 'shear.stop_strain'
            head, rest = key.split(".", 1)
            _fill(msg, {head: {rest: value}}, path, errors)
            continue
        where = path + "." + key if path else key
        f = _find_field(desc, key)
        if f is None:
            errors.append(FieldViolation(where, "no such field in %s%s" %
                                         (desc.full_name, _suggest(desc, key))))
            continue
        if value is None:
            continue
        if f.label == _d.FieldDescriptor.LABEL_REPEATED:
            if isinstance(value, (str, bytes, dict)) or not hasattr(value, "__iter__"):
                errors.append(FieldViolation(where, "%r is not a list" % (value,)))
                continue
            target = getattr(msg, f.name)
            for i, v in enumerate(value):
                w = "%s[%d]" % (where, i)
                if f.cpp_type == _d.FieldDescriptor.CPPTYPE_MESSAGE:
                    _fill(target.add(), v, w, errors)
                else:
                    try:
                        target.append(_scalar(f, v, w))
                    except ValueError as e:
                        errors.append(FieldViolation(w, str(e)))
            continue
        if f.cpp_type == _d.FieldDescriptor.CPPTYPE_MESSAGE:
            sub = getattr(msg, f.name)
            sub.SetInParent()
            _fill(sub, value, where, errors)
            continue
        try:
            setattr(msg, f.name, _scalar(f, value, where))
        except (ValueError, TypeError) as e:
            errors.append(FieldViolation(where, str(e)))


def to_message(value, cls, what=None):
    """A ``cls`` message from a dict (or a ``cls`` message, copied); raises InvalidArgument
    naming every bad field."""
    msg = cls()
    errors = []
    _fill(msg, value if value is not None else {}, "", errors)
    if errors:
        raise InvalidArgument("; ".join("%s: %s" % (v.field, v.description) for v in errors),
                              errors)
    return msg


def field_paths(desc, prefix=""):
    """Every scalar field's dotted path under a message descriptor, in field order."""
    out = []
    for f in desc.fields:
        p = prefix + f.name
        if f.cpp_type == _d.FieldDescriptor.CPPTYPE_MESSAGE and f.label != f.LABEL_REPEATED:
            out.extend(field_paths(f.message_type, p + "."))
        elif f.label != f.LABEL_REPEATED:
            out.append((p, f))
    return out


def field_value(msg, f):
    """A scalar field's value as Python (enum by name, unset optional -> None)."""
    if f.has_presence and not msg.HasField(f.name):
        return None
    v = getattr(msg, f.name)
    if f.cpp_type == _d.FieldDescriptor.CPPTYPE_ENUM:
        return f.enum_type.values_by_number[v].name if v in f.enum_type.values_by_number else v
    return v


def unit_of(name, f=None):
    """The unit a field's name carries by the API's rule (SI; 'Pa' for *_pa, ...); '-' for
    dimensionless numbers and counts, '' for text and enums. (No scalar field ends in a bare
    '_m': z_m is Z without rattlers.)"""
    if f is not None and f.cpp_type in (_d.FieldDescriptor.CPPTYPE_STRING,
                                        _d.FieldDescriptor.CPPTYPE_ENUM,
                                        _d.FieldDescriptor.CPPTYPE_BOOL):
        return ""
    leaf = name.rsplit(".", 1)[-1]
    for suffix, unit in (("_unix_ms", "ms since the Unix epoch"), ("_n_per_m", "N/m"),
                         ("_m_s", "m/s"), ("_pa", "Pa"), ("_deg", "deg"), ("_s", "s")):
        if leaf.endswith(suffix):
            return unit
    return "-"


def is_nan(x):
    return isinstance(x, float) and math.isnan(x)
