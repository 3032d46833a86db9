#!/usr/bin/env bash
# Runs `mg` on a table of hostile arguments and files, each under a time
# limit and an address-space limit, and checks that every one ends with the
# expected exit code (never a signal, an abort or a timeout) and a short
# message that names the problem.
#   tests/cli_hostile.sh <mg binary> <source dir> <work dir>
# Prints one line per case and a summary; exit 1 if any case fails.
set -u
MG=$1 SRC=$2 W=$3
LIMIT_S=${MG_HOSTILE_TIMEOUT:-60}
LIMIT_AS=$((3 << 30))  # bytes of address space: LibTorch's libraries map about 1 GB
rm -rf "$W" && mkdir -p "$W" || exit 1
cd "$W" || exit 1
fails=0 total=0

# run NAME WANT REGEX -- ARGS...: WANT is "ok" (exit 0) or "fail" (exit 1 or 2,
# CLI11's usage errors included). REGEX must match stderr + stdout.
run() {
  local name=$1 want=$2 re=$3
  shift 4
  total=$((total + 1))
  local t0=$(date +%s.%N)
  timeout -s KILL "$LIMIT_S" prlimit --as=$LIMIT_AS -- "$MG" "$@" > out.txt 2> err.txt < /dev/null
  local rc=$? dt
  dt=$(awk -v a="$t0" -v b="$(date +%s.%N)" 'BEGIN { printf "%.2f", b - a }')
  local why=""
  if [ "$want" = ok ] && [ $rc -ne 0 ]; then why="exit $rc, wanted 0"; fi
  if [ "$want" = fail ] && { [ $rc -eq 0 ] || [ $rc -gt 2 ]; }; then why="exit $rc, wanted 1 or 2"; fi
  [ $rc -eq 137 ] && why="killed after ${LIMIT_S} s (or by the memory limit)"
  if [ -z "$why" ] && ! grep -Eq -- "$re" err.txt out.txt; then why="no match for /$re/"; fi
  local errbytes=$(wc -c < err.txt)
  if [ -z "$why" ] && [ "$errbytes" -gt 2500 ]; then why="stderr is $errbytes bytes"; fi
  if [ -z "$why" ] && [ "$want" = fail ] && [ "$(grep -c . err.txt)" -gt 2 ]; then why="stderr has $(grep -c . err.txt) lines"; fi
  if [ -n "$why" ]; then
    fails=$((fails + 1))
    printf 'FAIL %-58s %6ss  %s\n     stderr: %s\n' "$name" "$dt" "$why" "$(head -c 300 err.txt | tr '\n' ' ')"
  else
    printf 'ok   %-58s %6ss  rc %d  %s\n' "$name" "$dt" $rc "$(grep -m1 -E -- "$re" err.txt out.txt | cut -d: -f2- | head -c 110)"
  fi
}

# ---- files ------------------------------------------------------------------
MODEL=$SRC/models/tiny.safetensors
CLIP=$SRC/tests/data/cmu_mb_07_01.bvh
TINY=$SRC/tests/data/bandai_walk_happy.bvh
mkdir -p skel data/skeletons && cp "$SRC"/data/skeletons/*.tsv skel/ && cp "$SRC"/data/skeletons/canonical.tsv data/skeletons/  # bench --config reads data/skeletons
manifest() {  # manifest NAME FILE: a one-clip manifest using the cmu joint map
  printf 'file\tstyle\tskeleton\n%s\tx\t%s\n' "$2" "${3:-cmu}" > "$1"
}
# A real clip whose Frames: times its channels wraps int64.
sed 's/^Frames:.*/Frames: 100000000000000000/' "$CLIP" > frames_overflow.bvh
manifest m_frames.tsv "$W/frames_overflow.bvh" cmu_motionbuilder
# 2000 frames at Frame Time 10 s (the run that wrote 1.27 GB at --fps 240).
{ sed '/^MOTION/,$d' "$TINY"; echo MOTION; echo "Frames: 2000"; echo "Frame Time: 10"
  row=$(sed -n '/^Frame Time/{n;p;q}' "$TINY"); for i in $(seq 2000); do echo "$row"; done; } > slow.bvh
manifest m_slow.tsv "$W/slow.bvh" bandai
# Root Xposition of 1e300 and 1e38.
for v in 1e300 1e38; do
  awk -v v=$v 'done==0 && prev ~ /^Frame Time/ { $1 = v; done = 1 } { print; prev = $0 }' "$TINY" > "root_$v.bvh"
  manifest "m_root_$v.tsv" "$W/root_$v.bvh" bandai
done
# A 5 MB joint name.
{ echo HIERARCHY; printf 'ROOT '; head -c 5000000 /dev/zero | tr '\0' n; echo; sed '1,2d' "$TINY"; } > longname.bvh
manifest m_longname.tsv "$W/longname.bvh" bandai
manifest m_zero.tsv /dev/zero bandai
# Models: metadata beyond float range, fps 1e-300.
edit_model() {  # edit_model OUT SED-EXPR: the tiny model with its JSON header edited, the 8-byte length fixed
  local n; n=$(od -An -t u8 -N 8 "$MODEL" | tr -d ' ')
  head -c $((8 + n)) "$MODEL" | tail -c "$n" | sed "$2" > hdr.json
  local m; m=$(stat -c %s hdr.json)
  printf "$(printf '%016x' "$m" | sed 's/\(..\)/\1 /g' | awk '{ for (i = NF; i > 0; i--) printf "\\x%s", $i }')" > "$1"
  cat hdr.json >> "$1"
  tail -c +$((9 + n)) "$MODEL" >> "$1"
}
edit_model pos_std_big.safetensors 's/\("pos_std":"\[\)[^,]*/\11e300/'
edit_model pos_mean_big.safetensors 's/\("pos_mean":"\[\)[^,]*/\11e300/'
edit_model fps_tiny.safetensors 's/\(\\"fps\\":\)[0-9.e+]*/\11e-300/'
truncate -s 3G sparse.safetensors
mkfifo fifo.bvh
echo old > target.bvh
ln -s target.bvh link.bvh
ln -s nowhere.bvh dangling.bvh
mkdir -p outdir
printf '[[0, 0],\n [4, 0]\n [8, 1]]\n' > badjson.json
printf '[[0, 0], [4, 0]]\n' > good.json
awk 'BEGIN { printf "["; for (i = 0; i < 1000000; i++) printf "%s[%d, %d]", i ? "," : "", i % 7, i % 5; print "]" }' > million.json
cat "$SRC/configs/tiny.json" > tiny.json
"$MG" data build --manifest "$SRC/tests/data/manifest_train.tsv" --skeletons "$SRC/data/skeletons" --out data.safetensors > /dev/null || exit 1
"$MG" train --config tiny.json --data data.safetensors --out run --iters 2 > /dev/null 2>&1 || exit 1
GEN=(generate --model "$MODEL" --path "0,0;3,0")

# ---- the table ----------------------------------------------------------------
echo "== BVH and datasets"
run "1 Frames: 1e17 on a real clip (int64 wrap)" fail "frames of .* channels is more than the limit" -- data build --manifest m_frames.tsv --skeletons skel --out d.safetensors
run "6 2000 frames at Frame Time 10 s, --fps 240" fail "not a capture's frame time" -- data build --manifest m_slow.tsv --skeletons skel --fps 240 --out d.safetensors
run "14 root Xposition 1e300" fail "no capture has values" -- data build --manifest m_root_1e300.tsv --skeletons skel --out d.safetensors
run "14 root Xposition 1e38" fail "no capture has values" -- data build --manifest m_root_1e38.tsv --skeletons skel --out d.safetensors
run "12 a 5 MB joint name" fail "longer than 256 bytes" -- data build --manifest m_longname.tsv --skeletons skel --out d.safetensors
run "5 a manifest row naming /dev/zero" fail "not a BVH file" -- data build --manifest m_zero.tsv --skeletons skel --out d.safetensors
run "   data build --fps nan" fail "expected a number in \[1, 240\]" -- data build --manifest m_zero.tsv --fps nan
run "   data info /dev/urandom" fail "header length|not a safetensors" -- data info /dev/urandom
echo "== weight files"
run "3 pos_std of 1e300" fail "pos_std" -- generate --model pos_std_big.safetensors --path "0,0;3,0" --out w.bvh
run "3 pos_mean of 1e300" fail "pos_mean" -- generate --model pos_mean_big.safetensors --path "0,0;3,0" --out w.bvh
run "3 bench of pos_std 1e300" fail "pos_std" -- bench --model pos_std_big.safetensors --reps 1
run "4 config fps 1e-300" fail "'fps' must be a number in \[1, 240\]" -- generate --model fps_tiny.safetensors --path "0,0;3,0" --out w.bvh
run "5 --model /dev/zero" fail "header is empty" -- generate --model /dev/zero
run "5 --model /dev/urandom" fail "header length|not a safetensors|header alone" -- generate --model /dev/urandom
run "5 --model a 3 GiB sparse file" fail "is 3221225472 bytes" -- generate --model sparse.safetensors
run "5 bench --config /dev/zero" fail "larger than the 1048576 bytes" -- bench --config /dev/zero
echo "== output paths"
run "2 --out a symbolic link: the link stays, its target is written" ok "wrote link.bvh" -- "${GEN[@]}" --out link.bvh
run "2 --out a dangling link is refused" fail "link to nothing" -- "${GEN[@]}" --out dangling.bvh
run "2 --out a folder is refused" fail "not a regular file" -- "${GEN[@]}" --out outdir
timeout 60 cat fifo.bvh > fifo_got.bvh & reader=$!  # bounded: an mg that replaces the FIFO never opens it
run "2 --out a FIFO is written into" ok "wrote fifo.bvh" -- "${GEN[@]}" --out fifo.bvh
wait $reader
# Devices: copies made here (never the system's own: an mg with the bug would replace them).
if mknod null_copy c 1 3 2> /dev/null && mknod full_copy c 1 7 2> /dev/null; then
  run "2 --out a copy of /dev/null stays a device" ok "wrote null_copy" -- "${GEN[@]}" --out null_copy
  run "2 --out a copy of /dev/full says the disk is full" fail "disk full" -- "${GEN[@]}" --out full_copy
  [ -c null_copy ] && [ -c full_copy ] || { echo "FAIL a device copy is no longer a character device"; fails=$((fails + 1)); }
else
  echo "skip device copies: mknod is not permitted here (the FIFO case covers streams)"
fi
[ -L link.bvh ] && grep -q '^HIERARCHY' target.bvh || { echo "FAIL link.bvh was replaced or target.bvh not written"; fails=$((fails + 1)); }
[ -p fifo.bvh ] && grep -q '^HIERARCHY' fifo_got.bvh || { echo "FAIL fifo.bvh was replaced or nothing came through it"; fails=$((fails + 1)); }
echo "== generate options"
run "11 --fps nan" fail "expected a number in \[1, 240\], not 'nan'" -- "${GEN[@]}" --fps nan --out w.bvh
run "11 --fps 1e9" fail "expected a number in \[1, 240\]" -- "${GEN[@]}" --fps 1e9 --out w.bvh
run "11 --speed nan" fail "expected a number in \[0.2, 5\]" -- "${GEN[@]}" --speed nan --out w.bvh
run "11 --strength inf" fail "expected a number in \[-3, 3\]" -- "${GEN[@]}" --strength inf --out w.bvh
run "11 --seed \"\"" fail "expected a whole number in \[0, 4294967295\]" -- "${GEN[@]}" --seed "" --out w.bvh
run "11 --seed -1" fail "expected a whole number" -- "${GEN[@]}" --seed -1 --out w.bvh
run "11 --seed 4294967296" fail "expected a whole number" -- "${GEN[@]}" --seed 4294967296 --out w.bvh
run "19 --style 'happy +'" fail "ends where a style name should follow" -- "${GEN[@]}" --style "happy +" --out w.bvh
run "19 --style '3'" fail "ends where a style name should follow" -- "${GEN[@]}" --style "3" --out w.bvh
run "19 --style an emoji" fail "found '😀'" -- "${GEN[@]}" --style "😀" --out w.bvh
run "13 --style layer mix without fine" fail "give both coarse=<style> and fine=<style>" -- "${GEN[@]}" --style "coarse=old" --out w.bvh
run "13 --style layer mix split 0" fail "split='0'; expected a level from 1 to" -- "${GEN[@]}" --style "coarse=old;fine=happy;split=0" --out w.bvh
run "13 --style 10000 semicolons" fail "longer than 4096 characters" -- "${GEN[@]}" --style "$(printf ';%.0s' $(seq 10000))" --out w.bvh
run "13 --style a layer mix walks" ok "style coarse=old:1;fine=happy:1;split=1" -- "${GEN[@]}" --style "coarse=old;fine=happy;split=1" --out w.bvh
run "   a slow style walked fast says its knees bend further" ok "swinging knees bent x 1\.1[0-9] \(faster than the 0\.90 m/s the style was trained up to\)" -- generate --model "$SRC/models/default.safetensors" --style sad --speed 1.8 --path "0,0;3,0" --out w.bvh
run "   at its natural speed it does not" ok "^speed 0\.60 m/s \(the mix's natural speed\), cadence [0-9.]+ steps/s, take: lean [-+0-9.]+ degrees, arm swing x [0-9.]+$" -- generate --model "$SRC/models/default.safetensors" --style sad --path "0,0;3,0" --out w.bvh
run "19 --path-file with broken JSON says where" fail "breaks at line 3, column 2" -- generate --model "$MODEL" --path-file badjson.json --out w.bvh
run "19 --path and --path-file together" fail "excludes" -- generate --model "$MODEL" --path "0,0;1,0" --path-file good.json --out w.bvh
run "   --path with one point" fail "at least two distinct points" -- generate --model "$MODEL" --path "1,1" --out w.bvh
run "   --path-file of a million points" fail "more than the limit of 9000 frames" -- generate --model "$MODEL" --path-file million.json --out w.bvh
run "12 a 120 kB unknown option is cut in the message" fail "\.\.\." -- generate --"$(head -c 120000 /dev/zero | tr '\0' x)"
echo "== train and bench"
run "8 train --batch 2000000000" fail "expected a whole number in \[1, 4096\]" -- train --config tiny.json --data data.safetensors --out r2 --batch 2000000000
run "19 train --iters -5" fail "expected a whole number in \[0, 10000000000\]" -- train --config tiny.json --data data.safetensors --out r2 --iters -5
run "   train --data /dev/zero" fail "header is empty" -- train --config tiny.json --data /dev/zero --out r3
run "9 bench --train-step --batch -4" fail "expected a whole number in \[1, 4096\]" -- bench --train-step --config tiny.json --batch -4
run "9 bench --train-step --batch 0" fail "expected a whole number in \[1, 4096\]" -- bench --train-step --config tiny.json --batch 0
run "10 bench --seconds 601" fail "expected a number in \[1, 600\]" -- bench --model "$MODEL" --seconds 601
run "10 bench --threads 256 is refused at once" fail "this machine has [0-9]+ cores" -- bench --model "$MODEL" --threads 256
run "   bench --config --no-libtorch: the core's rows alone" ok "^\| portable \(1 thread\)" -- bench --config tiny.json --no-libtorch --reps 1 --seconds 1
if grep -q "^| libtorch" out.txt; then fails=$((fails + 1)); echo "FAIL bench --config --no-libtorch printed a LibTorch row"; fi
echo "== checkpoints"
ck=run/checkpoint.pt
cp $ck good.pt
size=$(stat -c %s $ck)
printf '\xde\xad\xbe\xef' | dd of=$ck bs=1 seek=$((size * 6 / 10)) conv=notrunc status=none
run "16 resume from 4 flipped bytes at 60 %" fail "damaged: its checksum does not match" -- train --data data.safetensors --out run --resume --iters 3
run "16 export of the damaged run" fail "damaged" -- export run --out e.safetensors
cp good.pt $ck
# 17: a write that fails mid-checkpoint (a file-size limit stands in for a full disk).
ulimit_run() { bash -c "trap '' XFSZ; ulimit -f $1; exec \"\$0\" \"\$@\"" "$MG" "${@:2}"; }
total=$((total + 1))
ulimit_run 64 train --data data.safetensors --out run --resume --iters 4 > out.txt 2> err.txt
rc=$?
if [ $rc -eq 1 ] && grep -q "writing the checkpoint of iteration .* failed .*; the previous checkpoint is intact" err.txt && ! ls run | grep -q tmp && cmp -s good.pt $ck; then
  printf 'ok   %-58s         rc %d  %s\n' "17 a failed checkpoint write stops cleanly" $rc "$(grep -m1 checkpoint err.txt | head -c 110)"
else
  fails=$((fails + 1))
  printf 'FAIL %-58s rc %d  %s / %s\n' "17 a failed checkpoint write stops cleanly" $rc "$(head -c 300 err.txt)" "$(ls run)"
fi
run "17 ... and --resume works once it can write again" ok "" -- train --data data.safetensors --out run --resume --iters 4

echo "== the split (issue 16): mg links no LibTorch and hands training to mg-torch"
total=$((total + 1))
if ldd "$MG" | grep -q torch; then
  fails=$((fails + 1)); echo "FAIL mg links LibTorch: $(ldd "$MG" | grep torch | head -2 | tr '\n' ' ')"
else
  printf 'ok   %-58s         %s shared libraries, none of them LibTorch\n' "mg links only the core" "$(ldd "$MG" | wc -l)"
fi
run "   mg train runs in mg-torch" ok "train: done, 6 iterations" -- train --data data.safetensors --out run --resume --iters 6

echo "== signals"
# 8: SIGTERM was honoured only between iterations, so one huge iteration
# (batch 4096: 10-40 s here) ignored it. A second signal now stops at once;
# the first is honoured within 30 s (kSignalGraceSeconds, native_train/train.cpp).
total=$((total + 1))
"$MG" train --config tiny.json --data data.safetensors --out sig --iters 5 --batch 4096 > sig.out 2> sig.err & pid=$!
for i in $(seq 300); do [ -s sig/checkpoint.pt ] && break; sleep 0.1; done  # in the loop once its first checkpoint exists
sleep 1
kill -TERM $pid; sleep 1; t0=$(date +%s.%N); kill -TERM $pid
for i in $(seq 100); do kill -0 $pid 2> /dev/null || break; sleep 0.1; done
dt=$(awk -v a="$t0" -v b="$(date +%s.%N)" 'BEGIN { printf "%.2f", b - a }')
kill -KILL $pid 2> /dev/null
wait $pid; rc=$?
if [ $rc -eq 143 ] && grep -q "second signal: stopped without saving" sig.err && awk -v d="$dt" 'BEGIN { exit !(d < 5) }'; then
  printf 'ok   %-58s %6ss  rc %d  %s\n' "8 a second SIGTERM during a batch-4096 iteration stops at once" "$dt" $rc "$(grep -m1 'second signal' sig.err | head -c 100)"
else
  fails=$((fails + 1))
  printf 'FAIL %-58s %6ss  rc %d  %s\n' "8 a second SIGTERM during a batch-4096 iteration stops at once" "$dt" $rc "$(tail -c 300 sig.err)"
fi
[ -z "$(ls sig | grep tmp)" ] || { echo "FAIL a temporary file was left in sig/"; fails=$((fails + 1)); }

echo "$((total - fails)) of $total hostile cases passed"
[ $fails -eq 0 ]
