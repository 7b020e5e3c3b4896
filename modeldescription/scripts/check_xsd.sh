#!/usr/bin/env bash
# Test-only: validates the example model description against the FMI 2.0 XSD with xmllint and
# fmpy's model-description checks. The XSD files come from the fmpy package (PyPI), which ships them.
#   needs: xmllint (apt-get install -y libxml2-utils), python3 with fmpy (pip install fmpy)
set -euo pipefail
here="$(cd "$(dirname "$0")/.." && pwd)"
xsd_dir="$(python3 -c 'import fmpy, os; print(os.path.join(os.path.dirname(fmpy.__file__), "schema", "fmi2"))')"
export CARGO_TARGET_DIR="${CARGO_TARGET_DIR:-/work/target-md}"
cd "$here"
FMI2_XSD_DIR="$xsd_dir" cargo test -p modeldescription --test round_trip -- --exact \
    example_xml_is_printed_and_schema_checked
xml="$CARGO_TARGET_DIR/tmp/example_modelDescription.xml"
work="$(mktemp -d)"
cp "$xml" "$work/modelDescription.xml"
python3 - "$work/modelDescription.xml" <<'PY'
import sys
from fmpy.model_description import read_model_description
from fmpy.validation import validate_model_description
problems = validate_model_description(read_model_description(sys.argv[1], validate=True))
print("fmpy problems:", problems)
sys.exit(1 if problems else 0)
PY
rm -r "$work"
echo "XSD and fmpy checks passed: $xml"
