# Sourced by folds.sh and control.sh (needs B, R, py): score PRED -> its one-line figures,
# from PRED.json, which `m2v eval` writes once beside it.
score() {
  [ -f "$1.json" ] || "$B" eval --pred "$1" --root "$R" --json "$1.json" > /dev/null
  "$py" -c "import json,sys; v=json.load(open(sys.argv[1])); print(f\"accuracy {v['accuracy']:.3f} edit {v['edit']:.1f} F1@10 {v['f1@10']:.3f}\")" "$1.json"
}
