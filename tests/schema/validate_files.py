#!/usr/bin/env python3
"""Checks idisim's shipped JSON files against the schemas in docs/schema (docs/schema/README.md).

Usage: validate_files.py ROOT IDISIM_BINARY [--negative]

Every JSON file under models/, measurements/ and calibration/ is matched to its kind (by place,
then by content) and validated with the draft 2020-12 validator of python3-jsonschema; so are the
files `idisim init` writes (IDI and DI, into a temporary directory). A file the rules do not place
is an error (a new kind of file needs a rule here). --negative instead checks that files with an
unknown key or an out-of-range value fail their schema. Exit 77 (ctest: skipped) when the
jsonschema module is not installed.
"""
import json
import pathlib
import subprocess
import sys
import tempfile

try:
    import jsonschema
except ImportError:
    print("SKIPPED: python3-jsonschema is not installed (apt-get install python3-jsonschema); "
          "the shipped files were not checked against docs/schema", file=sys.stderr)
    sys.exit(77)


def kind_of(rel: pathlib.PurePosixPath, doc) -> str:
    parts = rel.parts
    if parts[0] == "models":
        if len(parts) >= 3 and parts[2] == "scenarios":
            return "scenario"
        if len(parts) >= 3 and parts[2] == "studies":
            return "study"
        if len(parts) >= 3 and parts[2] == "signals" and rel.name.endswith(".csv.json"):
            return ""  # the record idisim synthesize-speed writes beside a signal: not an input
        if rel.name == "engine.json":
            return "multi-model" if isinstance(doc, dict) and "cylinders" in doc else "model"
    if parts[0] == "measurements" and rel.name.endswith(".json"):
        return "measurement-set"
    if parts[0] == "calibration" and isinstance(doc, dict):
        if "targets" in doc:
            return "targets-recipe"
        if "measurements" in doc:
            return "recipe"
    raise SystemExit(f"{rel}: no rule says which schema this file has (tests/schema/validate_files.py)")


def validators(root: pathlib.Path):
    out = {}
    for f in sorted((root / "docs" / "schema").glob("*.schema.json")):
        schema = json.loads(f.read_text())
        jsonschema.Draft202012Validator.check_schema(schema)
        out[f.name[: -len(".schema.json")]] = jsonschema.Draft202012Validator(schema)
    return out


def errors(v, doc):
    return sorted(v.iter_errors(doc), key=lambda e: list(e.absolute_path))


def check(v, label, doc) -> bool:
    errs = errors(v, doc)
    for e in errs[:5]:
        ptr = "/" + "/".join(str(p) for p in e.absolute_path)
        print(f"{label}: {ptr}: {e.message}", file=sys.stderr)
    return not errs


def init_files(binary: str, tmp: pathlib.Path):
    """The files of `idisim init` for both templates."""
    args = {"idi": "--bore-mm 90 --stroke-mm 100 --con-rod-mm 170 --compression-ratio 21 "
                   "--speed-rpm 1800",
            "di": "--bore-mm 95 --stroke-mm 110 --con-rod-mm 180 --compression-ratio 18 "
                  "--speed-rpm 2000"}
    for t, a in args.items():
        out = tmp / t
        subprocess.run([binary, "init", "--template", t, *a.split(), "--out", str(out)],
                       check=True, stderr=subprocess.DEVNULL)
        yield out / "engine.json", "model"
        yield out / "measurements" / "set.json", "measurement-set"
        yield out / "calibration.json", "recipe"


def positive(root, binary, vs) -> int:
    bad = 0
    n = 0
    for base in ("models", "measurements", "calibration"):
        for f in sorted((root / base).rglob("*.json")):
            rel = pathlib.PurePosixPath(f.relative_to(root).as_posix())
            doc = json.loads(f.read_text())
            k = kind_of(rel, doc)
            if not k:
                continue
            n += 1
            if not check(vs[k], f"{rel} ({k})", doc):
                bad += 1
    with tempfile.TemporaryDirectory(prefix="idisim_schema_") as tmp:
        for f, k in init_files(binary, pathlib.Path(tmp)):
            n += 1
            if not check(vs[k], f"idisim init: {f.relative_to(tmp)} ({k})", json.loads(f.read_text())):
                bad += 1
    print(f"{n} files checked against docs/schema, {bad} invalid")
    return 1 if bad else 0


def negative(root, vs) -> int:
    e6 = json.loads((root / "models/ricardo-e6/engine.json").read_text())
    tue = json.loads((root / "models/tue-1d90/engine.json").read_text())
    recipe = json.loads((root / "calibration/ricardo-e6/steady.json").read_text())
    mset = json.loads((root / "measurements/ricardo-e6/load80.set.json").read_text())
    scen = json.loads((root / "models/ricardo-e6/scenarios/nominal.json").read_text())
    study = json.loads((root / "models/ricardo-e6/studies/publication.json").read_text())

    def edited(doc, f):
        d = json.loads(json.dumps(doc))
        f(d)
        return d

    # (label, kind, document, a phrase one of the validator's messages must contain)
    cases = [
        ("model: unknown key /geometry/bore_inch", "model",
         edited(e6, lambda d: d["geometry"].update(bore_inch=3)), "'bore_inch' was unexpected"),
        ("model: /geometry/bore_mm = -86 (range)", "model",
         edited(e6, lambda d: d["geometry"].update(bore_mm=-86)), "less than or equal to the minimum"),
        ("model: /combustion/main/K1 = 0 (range)", "model",
         edited(e6, lambda d: d["combustion"]["main"].update(K1=0)), "less than or equal to the minimum"),
        ("model: a key of another law (annand has no C1)", "model",
         edited(e6, lambda d: d["heat_transfer"]["main"].update(C1=2.28)), "'C1' was unexpected"),
        ("model: DI with a prechamber", "model",
         edited(tue, lambda d: d.update(prechamber=e6["prechamber"])), "False schema does not allow"),
        ("model: IDI without its prechamber", "model",
         edited(e6, lambda d: d.pop("prechamber")), "'prechamber' is a required property"),
        ("model: part of the transient hardware", "model",
         edited(e6, lambda d: d.pop("governor")), "'governor' is a dependency"),
        ("recipe: unknown key /solver/max_iteration", "recipe",
         edited(recipe, lambda d: d["solver"].update(max_iteration=5)), "'max_iteration' was unexpected"),
        ("measurement set: unknown key /points/0/operating/speed", "measurement-set",
         edited(mset, lambda d: d["points"][0]["operating"].update(speed=1500)), "'speed' was unexpected"),
        ("scenario: /inertia_kg_m2 = 0 (range)", "scenario",
         edited(scen, lambda d: d.update(inertia_kg_m2=0)), "less than the minimum of 0.001"),
        ("study: unknown key /designs/0/sweep/step", "study",
         edited(study, lambda d: d["designs"][0]["sweep"].update(step=1)), "'step' was unexpected"),
        ("study: a design of two kinds", "study",
         edited(study, lambda d: d["designs"][0].update(runs=[{"name": "a"}])), "valid under each of"),
    ]
    # The unedited files pass (else the cases prove nothing).
    for label, k, doc in [("E-6", "model", e6), ("1D90", "model", tue), ("recipe", "recipe", recipe),
                          ("set", "measurement-set", mset), ("scenario", "scenario", scen),
                          ("study", "study", study)]:
        if errors(vs[k], doc):
            print(f"{label}: the unedited file fails its schema", file=sys.stderr)
            return 1
    bad = 0
    for label, k, doc, phrase in cases:
        messages = []
        todo = errors(vs[k], doc)
        while todo:  # with the reasons inside anyOf/oneOf (an error's context)
            e = todo.pop(0)
            messages.append(e.message)
            todo.extend(e.context)
        hit = [m for m in messages if phrase in m]
        if hit:
            print(f"rejected as it should be: {label}: {hit[0][:100]}")
        else:
            print(f"NOT rejected with \"{phrase}\": {label} {messages[:3]}", file=sys.stderr)
            bad += 1
    print(f"{len(cases)} bad files, {bad} not rejected as expected")
    return 1 if bad else 0


def main():
    root = pathlib.Path(sys.argv[1])
    vs = validators(root)
    if "--negative" in sys.argv[2:]:
        return negative(root, vs)
    return positive(root, sys.argv[2], vs)


if __name__ == "__main__":
    sys.exit(main())
