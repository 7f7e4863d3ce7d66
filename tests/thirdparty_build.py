"""Build the third-party-style test FMUs (thirdparty_models + thirdparty_fmus/*.c) with gcc.

    build("dahlquist", 2) -> Path of dahlquist.fmu (FMI 2) / dahlquist_fmi3.fmu (FMI 3)

From one spec: modelDescription.xml (FMI 2 or FMI 3), the C variable table `vars.h` (value
reference, type, field, element count, the phases in which the standard allows setting it)
with the start values. Cached like fmus.build: the key hashes every source and the XML; an
entry is verified before use (fmus.cache); nothing of it is kept in git.
"""

from __future__ import annotations

import hashlib
import math
import shutil
import subprocess
import zipfile
from pathlib import Path
from xml.sax.saxutils import quoteattr

import fmpy
from thirdparty_models import MODELS, Model, Var

from fmus import cache
from fmus.build import CC, FMI_HEADERS, cache_dir

SRC = Path(__file__).resolve().parent / "thirdparty_fmus"
CFLAGS = (
    "-O2",
    "-fPIC",
    "-shared",
    "-ffp-contract=off",
    "-Wall",
    "-Wextra",
    "-Wno-unused-parameter",
    "-Werror",
)
_C_TYPE = {
    "Float64": ("T_F64", "double"), "Float32": ("T_F32", "float"), "Int8": ("T_I8", "int8_t"),
    "UInt8": ("T_U8", "uint8_t"), "Int16": ("T_I16", "int16_t"), "UInt16": ("T_U16", "uint16_t"),
    "Int32": ("T_I32", "int32_t"), "UInt32": ("T_U32", "uint32_t"), "Int64": ("T_I64", "int64_t"),
    "UInt64": ("T_U64", "uint64_t"), "Boolean": ("T_BOOL", "bool"),
    "Enumeration": ("T_ENUM", "int64_t"),
    "String": ("T_STR", "Str"), "Binary": ("T_BIN", "Bin"), "Clock": ("T_CLOCK", "bool"),
}  # fmt: skip
_FMI2_ELEMENT = {"Float64": "Real", "Int32": "Integer", "Boolean": "Boolean",
                 "Enumeration": "Enumeration", "String": "String"}  # fmt: skip
_UNITS = {"m": 'm="1"', "m/s": 'm="1" s="-1"', "m/s2": 'm="1" s="-2"', "s": 's="1"'}
ENUM_ITEMS = (("red", 1), ("green", 2), ("blue", 3))


def file_name(model: str, fmi: int) -> str:
    return f"{model}.fmu" if fmi == 2 else f"{model}_fmi3.fmu"


def build(model: str, fmi: int) -> Path:
    """The FMU of `model` for FMI version `fmi` (built on demand, cached)."""
    spec = MODELS[model]
    if fmi not in spec.fmi:
        raise ValueError(f"{model} has no FMI {fmi} variant")
    sources = [SRC / "model.h", SRC / "glue.h", SRC / f"fmi{fmi}_glue.c", SRC / f"{model}.c"]
    h = hashlib.sha256(str(spec).encode() + CC.encode() + " ".join(CFLAGS).encode())
    for p in sources:
        h.update(p.read_bytes())
    token = (
        "{"
        + h.hexdigest()[:8]
        + "-"
        + h.hexdigest()[8:12]
        + "-4000-8000-"
        + h.hexdigest()[12:24]
        + "}"
    )
    xml = model_description(spec, fmi, token)
    key = hashlib.sha256(h.digest() + xml.encode()).hexdigest()[:24]
    target = cache_dir() / f"thirdparty-{key}" / file_name(model, fmi)
    if cache.lookup(target, xml) is None:
        _build_into(spec, fmi, xml, token, target)
    return target


def _build_into(spec: Model, fmi: int, xml: str, token: str, target: Path) -> None:
    work = cache.new_build_folder(target.parent.parent)
    try:
        (work / "vars.h").write_text(vars_header(spec, fmi, token))
        plat = fmpy.platform if fmi == 2 else fmpy.platform_tuple
        lib = work / "fmu" / "binaries" / plat / f"{spec.name}{fmpy.sharedLibraryExtension}"
        lib.parent.mkdir(parents=True)
        glue = str(SRC / f"fmi{fmi}_glue.c")
        cmd = [CC, *CFLAGS, f"-I{FMI_HEADERS}", f"-I{SRC}", f"-I{work}",
               f'-DMODEL_SOURCE="{spec.name}.c"', glue, "-o", str(lib), "-lm"]  # fmt: skip
        run = subprocess.run(cmd, capture_output=True, text=True)
        if run.returncode:
            raise RuntimeError(f"building {spec.name} (FMI {fmi}) failed:\n{run.stderr}")
        entry = work / "entry"
        entry.mkdir()
        with zipfile.ZipFile(entry / target.name, "w", zipfile.ZIP_DEFLATED) as zf:
            zf.writestr("modelDescription.xml", xml)
            zf.write(lib, lib.relative_to(work / "fmu").as_posix())
            for name, text in spec.resources.items():
                zf.writestr(f"resources/{name}", text)
            for p in (
                SRC / "model.h",
                SRC / "glue.h",
                SRC / f"fmi{fmi}_glue.c",
                SRC / f"{spec.name}.c",
            ):
                zf.write(p, f"sources/{p.name}")
        cache.commit(entry, target)
    finally:
        shutil.rmtree(work, ignore_errors=True)


# --- the variables as the FMI version sees them ------------------------------------------
def _size(v: Var, spec: Model) -> int:
    return math.prod(_dim(d, spec) for d in v.dims)


def _dim(d: int | str, spec: Model) -> int:
    if isinstance(d, int):
        return d
    return int(next(x.start for x in spec.variables if x.name == d))


def _starts(v: Var) -> list:
    if v.start is None:
        return []
    return list(v.start) if isinstance(v.start, tuple) else [v.start]


def scalars(spec: Model, fmi: int) -> list[tuple[str, Var, int, int]]:
    """(name, variable, element offset, vr) of every FMI variable: FMI 3 keeps arrays whole
    (offset -1); FMI 2 has one scalar per element, named by the structured convention."""
    out, vr = [], 1
    for v in spec.variables:
        if fmi not in v.fmi:
            continue
        if fmi == 3 or not v.dims:
            out.append((v.name, v, -1, vr))
            vr += 1
            continue
        shape = [_dim(d, spec) for d in v.dims]
        for k in range(math.prod(shape)):
            idx, rest = [], k
            for n in reversed(shape):
                idx.insert(0, rest % n + 1)
                rest //= n
            out.append((f"{v.name}[{','.join(map(str, idx))}]", v, k, vr))
            vr += 1
    return out


def _initial(v: Var) -> str | None:
    return v.initial


def settable(v: Var) -> int:
    """SET_* bits (model.h) from causality, variability and initial (FMI 2 table 2.2.7,
    FMI 3 2.4.7.5): inputs always; exact/approx before initialisation; exact during it;
    tunable parameters also in step mode."""
    if v.causality == "input":
        return 7
    if v.variability == "constant" or v.initial not in ("exact", "approx"):
        return 0
    bits = 1
    if v.initial == "exact":
        bits |= 2
    if v.variability == "tunable" and v.causality == "parameter":
        bits |= 4
    return bits


def _literal(typ: str, value) -> str:
    if typ in ("Float64", "Float32"):
        text = float(value).hex()
        return f"(float){text}" if typ == "Float32" else text
    if typ in ("Boolean", "Clock"):
        return "true" if value else "false"
    if typ.startswith("UInt"):
        return f"UINT64_C({int(value)})"
    return f"INT64_C({int(value)})"


def vars_header(spec: Model, fmi: int, token: str) -> str:
    rows, start = [], []
    for name, v, k, vr in scalars(spec, fmi):
        tag, ctype = _C_TYPE[v.type]
        count = _size(v, spec) if (v.dims and k < 0) else 1
        offset = f"offsetof(ModelData, {v.name})" + (f" + {k} * sizeof({ctype})" if k >= 0 else "")
        rows.append(f'    {{{vr}, {tag}, {offset}, {count}, {settable(v)}, "{name}"}},')
    for v in spec.variables:
        for k, value in enumerate(_starts(v)):
            at = f"m->{v.name}" + (f"[{k}]" if v.dims else "")
            if v.type == "String":
                start.append(f'    snprintf({at}, sizeof(Str), "%s", "{value}");')
            elif v.type == "Binary":
                data = ", ".join(str(b) for b in value)
                start.append(f"    {at}.size = {len(value)};")
                start.append(f"    memcpy({at}.data, (const uint8_t[]){{{data}}}, {len(value)});")
            else:
                start.append(f"    {at} = {_literal(v.type, value)};")
    return "\n".join([
        "/* generated by tests/thirdparty_build.py */",
        f'#define MODEL_GUID "{token}"',
        "static const VarInfo VARS[] = {",
        "    {0, T_F64, offsetof(ModelData, time), 1, 0, \"time\"},",
        *rows,
        "};",
        "#define N_VARS (sizeof VARS / sizeof VARS[0])",
        "static void vars_start(ModelData *m) {",
        *start,
        "}",
        "",
    ])  # fmt: skip


# --- modelDescription.xml ----------------------------------------------------------------
def _xml_value(typ: str, value) -> str:
    if typ in ("Boolean",):
        return "true" if value else "false"
    if typ == "Binary":
        return bytes(value).hex()
    if typ in ("Float64", "Float32"):
        return repr(float(value))
    return str(value)


def _attrs(**kw) -> str:
    return "".join(f" {k}={quoteattr(str(v))}" for k, v in kw.items() if v is not None)


def model_description(spec: Model, fmi: int, token: str) -> str:
    items = scalars(spec, fmi)
    vrs = {name: vr for name, _, _, vr in items}
    index = {name: i + 2 for i, (name, *_) in enumerate(items)}  # 1 is `time`
    members: dict[str, list[str]] = {}
    for name, v, _, _ in items:
        members.setdefault(v.name, []).append(name)
    units = sorted({v.unit for v in spec.variables if v.unit})
    lines = ['<?xml version="1.0" encoding="UTF-8"?>']
    head = dict(fmiVersion=f"{fmi}.0", modelName=spec.name, description=spec.description)
    if fmi == 2:
        head |= dict(
            guid=token, generationTool="afp-cosim tests", variableNamingConvention="structured"
        )
    else:
        head |= dict(instantiationToken=token, generationTool="afp-cosim tests")
    lines.append(f"<fmiModelDescription{_attrs(**head)}>")
    st = "state" if fmi == 2 else "State"
    cs = {"modelIdentifier": spec.name, "canHandleVariableCommunicationStepSize": "true",
          f"canGetAndSetFMU{st}": "true", f"canSerializeFMU{st}": "true"}  # fmt: skip
    if fmi == 3:
        cs["hasEventMode"] = "true" if any(v.type == "Clock" for v in spec.variables) else "false"
    cs |= spec.capabilities.get(fmi, {})
    lines.append(f"  <CoSimulation{_attrs(**cs)}/>")
    if units:
        lines.append("  <UnitDefinitions>")
        lines += [f'    <Unit name="{u}"><BaseUnit {_UNITS[u]}/></Unit>' for u in units]
        lines.append("  </UnitDefinitions>")
    if any(v.type == "Enumeration" for v in spec.variables):
        items_xml = "".join(f'<Item name="{n}" value="{k}"/>' for n, k in ENUM_ITEMS)
        if fmi == 2:
            lines.append(f'  <TypeDefinitions><SimpleType name="Color"><Enumeration>{items_xml}'
                         "</Enumeration></SimpleType></TypeDefinitions>")  # fmt: skip
        else:
            lines.append(f'  <TypeDefinitions><EnumerationType name="Color">{items_xml}'
                         "</EnumerationType></TypeDefinitions>")  # fmt: skip
    lines.append('  <LogCategories><Category name="logEvents"/><Category name="logStatusError"/>'
                 "</LogCategories>")  # fmt: skip
    lines.append(
        f'  <DefaultExperiment startTime="0" stopTime="{spec.stop}" stepSize="{spec.step}"/>'
    )
    lines.append("  <ModelVariables>")
    if fmi == 2:
        lines.append('    <ScalarVariable name="time" valueReference="0" causality="independent" '
                     'variability="continuous"><Real/></ScalarVariable>')  # fmt: skip
    else:
        lines.append('    <Float64 name="time" valueReference="0" causality="independent" '
                     'variability="continuous"/>')  # fmt: skip
    for name, v, k, vr in items:
        lines.append("    " + (_var2(name, v, k, vr) if fmi == 2 else _var3(v, vr, vrs, spec)))
    lines.append("  </ModelVariables>")
    lines.append("  <ModelStructure>")
    outputs = [(name, v) for name, v, _, _ in items if v.causality == "output"]
    initial = [name for name, v in outputs if v.initial in ("calculated", "approx")]
    for name, v in outputs:
        deps = None
        if v.depends is not None:
            dep_names = [m for d in v.depends for m in members[d]]
            deps = " ".join(str(index[d] if fmi == 2 else vrs[d]) for d in dep_names)
        if fmi == 2:
            lines.append(
                f"    <Outputs><Unknown{_attrs(index=index[name], dependencies=deps)}/></Outputs>"
            )
        else:
            lines.append(f"    <Output{_attrs(valueReference=vrs[name], dependencies=deps)}/>")
    for name in initial:
        if fmi == 2:
            lines.append(f'    <InitialUnknowns><Unknown index="{index[name]}"/></InitialUnknowns>')
        else:
            lines.append(f'    <InitialUnknown valueReference="{vrs[name]}"/>')
    lines.append("  </ModelStructure>")
    lines.append("</fmiModelDescription>")
    text = "\n".join(lines) + "\n"
    if fmi == 2:  # one <Outputs> / <InitialUnknowns> element each, holding every Unknown
        for tag in ("Outputs", "InitialUnknowns"):
            text = text.replace(f"</{tag}>\n    <{tag}>", "\n      ")
    return text


def _var2(name: str, v: Var, k: int, vr: int) -> str:
    element = _FMI2_ELEMENT[v.type]
    starts = _starts(v)
    start = _xml_value(v.type, starts[k if k >= 0 else 0]) if starts else None
    inner = _attrs(declaredType="Color" if v.type == "Enumeration" else None, start=start,
                   unit=v.unit or None)  # fmt: skip
    outer = _attrs(name=name, valueReference=vr, description=v.description or None,
                   causality=v.causality, variability=v.variability, initial=v.initial)  # fmt: skip
    return f"<ScalarVariable{outer}><{element}{inner}/></ScalarVariable>"


def _var3(v: Var, vr: int, vrs: dict[str, int], spec: Model) -> str:
    starts = _starts(v)
    start = None
    if starts and v.type not in ("String", "Binary"):
        start = " ".join(_xml_value(v.type, s) for s in starts)
    attrs = dict(name=v.name, valueReference=vr, description=v.description or None,
                 causality=v.causality, variability=v.variability, initial=v.initial)  # fmt: skip
    if v.type == "Enumeration":
        attrs["declaredType"] = "Color"
    if v.type == "Clock":
        attrs |= dict(intervalVariability="constant", intervalDecimal=v.interval)
    if v.clocks:
        attrs["clocks"] = vrs[v.clocks]
    attrs |= dict(start=start, unit=v.unit or None)
    children = ""
    if v.type in ("String", "Binary") and starts:
        children += "".join(f"<Start value={quoteattr(_xml_value(v.type, s))}/>" for s in starts)
    for d in v.dims:
        children += (
            f'<Dimension start="{d}"/>'
            if isinstance(d, int)
            else f'<Dimension valueReference="{vrs[d]}"/>'
        )
    if children:
        return f"<{v.type}{_attrs(**attrs)}>{children}</{v.type}>"
    return f"<{v.type}{_attrs(**attrs)}/>"


if __name__ == "__main__":  # python tests/thirdparty_build.py bouncing 2 out/
    import sys

    name, fmi, out = sys.argv[1], int(sys.argv[2]), Path(sys.argv[3])
    out.mkdir(parents=True, exist_ok=True)
    print(shutil.copy(build(name, fmi), out / file_name(name, fmi)))
