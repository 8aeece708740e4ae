#!/usr/bin/python3
"""Checks a cdkf command's --json output against its schema in this folder.

Usage: schema/json/validate.py SCHEMA [FILE]   (FILE or standard input; SCHEMA e.g. runs)
Exit 0 valid, 1 invalid (every error printed with where it is), 2 usage or unreadable input.
Needs python3-jsonschema (Debian's package; scripts/install-deps.sh installs it).

"integer" is stricter here than in JSON Schema: a number written with a fraction or an
exponent (3.0, 3e0) is not an integer, since a count that a command writes as 3.0 is a defect.
"""
import json
import pathlib
import sys

import jsonschema

HERE = pathlib.Path(__file__).resolve().parent


def main(argv):
    if len(argv) not in (2, 3):
        print(__doc__.strip(), file=sys.stderr)
        return 2
    store = {}
    for path in HERE.glob("*.schema.json"):
        schema = json.loads(path.read_text())
        store[schema["$id"]] = schema
    name = argv[1]
    wanted = [s for s in store.values() if s["$id"].endswith("/" + name + ".schema.json")]
    if not wanted:
        names = sorted(p.name[: -len(".schema.json")] for p in HERE.glob("*.schema.json"))
        print(f"validate.py: no schema '{name}' (one of {' '.join(names)})", file=sys.stderr)
        return 2
    try:
        text = pathlib.Path(argv[2]).read_text() if len(argv) == 3 else sys.stdin.read()
        doc = json.loads(text)
    except (OSError, ValueError) as e:
        print(f"validate.py: {argv[2] if len(argv) == 3 else 'stdin'}: {e}", file=sys.stderr)
        return 2
    schema = wanted[0]
    jsonschema.Draft202012Validator.check_schema(schema)
    resolver = jsonschema.RefResolver(base_uri=schema["$id"], referrer=schema, store=store)
    checker = jsonschema.Draft202012Validator.TYPE_CHECKER.redefine(
        "integer", lambda _, v: isinstance(v, int) and not isinstance(v, bool))
    strict = jsonschema.validators.extend(jsonschema.Draft202012Validator, type_checker=checker)
    validator = strict(schema, resolver=resolver)
    errors = sorted(validator.iter_errors(doc), key=lambda e: list(e.absolute_path))
    for e in errors:
        where = "/".join(str(p) for p in e.absolute_path) or "(top)"
        print(f"{name}: {where}: {e.message}", file=sys.stderr)
    return 1 if errors else 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
