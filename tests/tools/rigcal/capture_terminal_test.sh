#!/usr/bin/env bash
# SPDX-License-Identifier: Apache-2.0
# `rigcal capture`'s live view in a real terminal: tmux panes of 80 and 120
# columns run a virtual capture; the screen at the end must hold the log
# lines whole and in order above exactly one live block (no stale or
# overwritten lines), no block line wider than the pane. Through a pipe the
# output has no escape codes and periodic plain lines.
#
# usage: capture_terminal_test.sh RIGCAL
set -euo pipefail
rigcal=$1
work=$(mktemp -d "${TMPDIR:-/tmp}/rigcal_term.XXXXXX")
server="rigcal-term-$$"
cleanup() {
  tmux -L "$server" kill-server 2>/dev/null || true
  rm -rf "$work"
}
trap cleanup EXIT
fail() {
  echo "FAIL: $*" >&2
  exit 1
}
capture_args=(capture --virtual --cameras 3 --width 640 --height 360 --epochs 3)

for cols in 80 120; do
  out="$work/c$cols"
  tmux -L "$server" -f /dev/null new-session -d -x "$cols" -y 50 -s "t$cols" \
    "$rigcal ${capture_args[*]} --out $out; echo EXIT=\$?; sleep 600"
  screen="$work/screen$cols"
  done_=0
  for _ in $(seq 1 600); do  # up to 5 minutes on a loaded machine
    tmux -L "$server" capture-pane -p -J -S - -t "t$cols" >"$screen"
    if grep -q '^EXIT=' "$screen"; then
      done_=1
      break
    fi
    sleep 0.5
  done
  [ "$done_" = 1 ] || fail "$cols columns: the capture did not end: $(cat "$screen")"
  grep -q '^EXIT=0$' "$screen" || fail "$cols columns: the capture failed: $(cat "$screen")"
  sed -i -e 's/[[:space:]]*$//' -e '/^$/d' "$screen"

  # Every line is one of ours, whole: a log line, the program's lines, or a
  # line of the block.
  while IFS= read -r line; do
    case "$line" in
      "capturing 3 epochs into "*) ;;
      [0-9][0-9][0-9][0-9]-[0-9][0-9]-[0-9][0-9]\ *\ info\ \[*\]\ *) ;;
      [0-9][0-9][0-9][0-9]-[0-9][0-9]-[0-9][0-9]\ *\ warning\ \[*\]\ *) ;;
      "rigcal capture: warning: "*) ;;
      "3 epochs stored in "*) ;;
      "not enough yet: "* | "every camera is enough"* | "  camera "[0-9]* | "    "* | "  to add epochs, "*) ;;
      "next: rigcal calibrate --field "*) ;;
      EXIT=0) ;;
      "rig "* | cam[0-9]* | c[0-9]*)
        [ "${#line}" -lt "$cols" ] || fail "$cols columns: a block line of ${#line}: '$line'"
        ;;
      *) fail "$cols columns: a garbled line: '$line'"$'\n'"$(cat "$screen")" ;;
    esac
  done <"$screen"

  # The three epochs' log lines, in order, once each.
  got=$(grep -o 'epoch e000[0-9] stored' "$screen" | tr '\n' ' ')
  [ "$got" = "epoch e0000 stored epoch e0001 stored epoch e0002 stored " ] ||
    fail "$cols columns: epoch lines '$got'"$'\n'"$(cat "$screen")"
  # Exactly one block, at the end: one rig line, one line per camera.
  [ "$(grep -c '^rig ' "$screen")" = 1 ] || fail "$cols columns: stale blocks"$'\n'"$(cat "$screen")"
  [ "$(grep -cE '^(cam|c)[0-9]' "$screen")" = 3 ] || fail "$cols columns: camera lines"$'\n'"$(cat "$screen")"
  grep -qE '^rig [a-z]+ .*3/3 epochs' "$screen" || fail "$cols columns: no final rig line"
  grep -E '^(cam|c)0' "$screen" | grep -E '(labelled|pts) +[0-9]+/6' >/dev/null ||
    fail "$cols columns: no labelled count"
  # 640x360 is too small for most markers: the log says so, whole, above the block.
  grep -qE ' warning \[rigcal\] camera [0-9]: [0-9]+ markers? seen but too small to read' "$screen" ||
    fail "$cols columns: no too-small warning"$'\n'"$(cat "$screen")"
  # The end: what each camera lacks, and the command to run next.
  grep -qE '^(not enough yet: camera|every camera is enough)' "$screen" ||
    fail "$cols columns: no end-of-capture verdict"$'\n'"$(cat "$screen")"
  grep -q "^next: rigcal calibrate --field $out/field.csv --sessions $out/sessions " "$screen" ||
    fail "$cols columns: no next command"$'\n'"$(cat "$screen")"
  tmux -L "$server" kill-session -t "t$cols"
  echo "ok: $cols columns"
done

# Through a pipe: plain lines, no escape codes.
"$rigcal" "${capture_args[@]}" --out "$work/pipe" 2>"$work/pipe.err" | cat >"$work/pipe.txt"
if grep -q $'\x1b' "$work/pipe.txt"; then fail "escape codes in piped output"; fi
[ "$(grep -c '^rig ' "$work/pipe.txt")" -ge 3 ] || fail "no periodic lines: $(cat "$work/pipe.txt")"
grep -q '^3 epochs stored in ' "$work/pipe.txt" || fail "no end line: $(cat "$work/pipe.txt")"
echo "ok: pipe"
