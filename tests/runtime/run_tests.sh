#!/bin/sh
# run_tests.sh - build and run the runtime's C tests and CLI checks.
#
#   sh tests/runtime/run_tests.sh LIBDIR [LABEL]
#
# LIBDIR holds libmdlc_runtime.a (built by `make -C runtime`, which calls
# this script from its `test` target for a normal and a sanitizer build).
# CC and CFLAGS come from the environment. Exits non-zero on any failure.
set -u
here=$(cd "$(dirname "$0")" && pwd)
root=$(cd "$here/../.." && pwd)
libdir=${1:?usage: run_tests.sh LIBDIR [LABEL]}
label=${2:-}
CC=${CC:-gcc}
CFLAGS=${CFLAGS:--std=c99 -Wall -Wextra -Werror -pedantic -O2}
out="$libdir/tests"
lib="$libdir/libmdlc_runtime.a"
inc="$root/runtime/include"
fails=0
checks=0
# a sanitizer finding must never pass for an expected exit status
ASAN_OPTIONS=${ASAN_OPTIONS:-exitcode=99:detect_leaks=1}
UBSAN_OPTIONS=${UBSAN_OPTIONS:-exitcode=99:print_stacktrace=1}
export ASAN_OPTIONS UBSAN_OPTIONS
rm -rf "$out" && mkdir -p "$out" || exit 1

fail() { echo "FAIL: $*" >&2; fails=$((fails + 1)); }
ok() { checks=$((checks + 1)); }

# build: compile and link, stop the script on a build error
build() {
    # shellcheck disable=SC2086
    $CC $CFLAGS -I"$inc" "$@" || { echo "build failed: $*" >&2; exit 1; }
}

# ---------------------------------------------------------------- C tests
for m in decay oscillator loop fail; do
    build -Dmdlc_generated_model=${m}_model -c "$here/models/$m.c" -o "$out/$m.o"
done
build -c "$here/models/stiff.c" -o "$out/stiff.o"
build "$here/test_stiff.c" "$out/stiff.o" "$out/decay.o" "$out/oscillator.o" "$lib" -lm \
    -o "$out/test_stiff"
build "$here/test_newton.c" "$lib" -lm -o "$out/test_newton"
build "$here/test_solvers.c" "$out/decay.o" "$out/oscillator.o" "$out/loop.o" "$out/fail.o" \
    "$lib" -lm -o "$out/test_solvers"
build "$here/test_csv.c" "$lib" -lm -o "$out/test_csv"
"$out/test_newton" && ok || fail test_newton
"$out/test_csv" 2>"$out/test_csv.err" &&
    ! grep -qE 'runtime error:|Sanitizer' "$out/test_csv.err" && ok ||
    { cat "$out/test_csv.err" >&2; fail test_csv; }
"$out/test_solvers" "$out" 2>"$out/test_solvers.err" &&
    ! grep -qE 'runtime error:|Sanitizer' "$out/test_solvers.err" && ok ||
    { cat "$out/test_solvers.err" >&2; fail test_solvers; }
for m in ball sampled twocross; do
    build -Dmdlc_generated_model=${m}_model -c "$here/models/$m.c" -o "$out/${m}_model.o"
done
build "$here/test_events.c" "$out/ball_model.o" "$out/sampled_model.o" "$out/twocross_model.o" \
    "$lib" -lm -o "$out/test_events"
"$out/test_events" "$out" 2>"$out/test_events.err" &&
    ! grep -qE 'runtime error:|Sanitizer' "$out/test_events.err" && ok ||
    { cat "$out/test_events.err" >&2; fail test_events; }
"$out/test_stiff" 2>"$out/test_stiff.err" &&
    ! grep -qE 'runtime error:|Sanitizer' "$out/test_stiff.err" && ok ||
    { cat "$out/test_stiff.err" >&2; fail test_stiff; }

# ---------------------------------------------------------------- CLI tests
for m in decay loop fail ball sampled; do
    build "$here/models/$m.c" "$lib" -lm -o "$out/$m"
done

# sim EXPECTED_EXIT MODEL ARGS...: run in $out, stdout/stderr to $out/std{out,err}
sim() {
    want=$1 model=$2
    shift 2
    (cd "$out" && "./$model" "$@" >stdout 2>stderr)
    got=$?
    if grep -qE 'runtime error:|Sanitizer' "$out/stderr"; then
        fail "$model $*: sanitizer report"; cat "$out/stderr" >&2
    elif [ "$got" -eq "$want" ]; then ok; else
        fail "$model $*: exit $got, expected $want"; cat "$out/stderr" >&2
    fi
}
# has FILE TEXT: FILE contains the fixed string TEXT
has() {
    if grep -qF -- "$2" "$out/$1"; then ok; else
        fail "$1 lacks '$2'"; sed 's/^/    /' "$out/$1" >&2
    fi
}
# near FILE COLUMN EXPECTED TOL: the last row's COLUMN (1 = time) is EXPECTED +- TOL
near() {
    if tail -n 1 "$out/$1" | awk -F, -v c="$2" -v e="$3" -v tol="$4" \
        '{ d = $c - e; if (d < 0) d = -d; exit !(d <= tol) }'; then ok; else
        fail "$1: last row column $2 = $(tail -n 1 "$out/$1" | cut -d, -f"$2"), expected $3"
    fi
}
# lines FILE N: FILE has N lines
lines() {
    n=$(wc -l <"$out/$1")
    if [ "$n" -eq "$2" ]; then ok; else fail "$1 has $n lines, expected $2"; fi
}

sim 0 decay --help
has stdout "--stop-time"
has stdout "--param NAME=VALUE"
sim 0 decay -h
sim 0 decay --list-vars
has stdout "$(printf 'variable\tx\tm\tdecaying state')"
has stdout "$(printf 'parameter\tk2\t2\tcomputed\t1/s')"
has stdout "$(printf 'parameter\tn\t3\tstructural')"
sim 0 decay --list-vars --param k=4
has stdout "$(printf 'parameter\tk2\t8\tcomputed')"

# defaults: Decay_res.csv in the current directory, 11 rows, exact header
sim 0 decay --quiet
lines Decay_res.csv 12
has Decay_res.csv '"time","x","der(x)","y"'
[ "$(head -n 1 "$out/Decay_res.csv")" = '"time","x","der(x)","y"' ] && ok || fail "header"
[ "$(sed -n 2p "$out/Decay_res.csv")" = '0,1,-1,2' ] && ok || fail "first row"
near Decay_res.csv 1 1 0
near Decay_res.csv 2 0.36787944117144233 1e-6
[ -s "$out/stderr" ] && fail "stderr not empty on success" || ok

# --param changes the result (both spellings), computed parameters follow
sim 0 decay --param k=2 --output k2.csv
near k2.csv 2 0.1353352832366127 1e-6
near k2.csv 4 0.5413411329464508 4e-6
sim 0 decay --param=k=2 --param x0=3 --output=k2b.csv --stop-time=2 --interval 0.5
lines k2b.csv 6
near k2b.csv 1 2 0
near k2b.csv 2 0.054946916666202536 1e-6
sim 0 decay --solver rk4 --step 0.001 --output rk4.csv
near rk4.csv 2 0.36787944117144233 1e-12
sim 0 decay --solver bdf --tolerance 1e-8 --output bdf.csv
near bdf.csv 2 0.36787944117144233 1e-6
lines bdf.csv 12
sim 0 decay --solver auto --stats --output auto.csv
has stderr "solver                dopri5"
has stderr "function evaluations"
has stderr "LU factorizations"
sim 0 decay --solver=rk4 --output rk4b.csv --interval 0.3
lines rk4b.csv 6
near rk4b.csv 1 1 0
sim 0 decay --tolerance 1e-10 --start-time 1 --stop-time 3 --output tol.csv
near tol.csv 2 0.1353352832366127 1e-9
sim 0 decay --output - --stop-time 0.2
lines stdout 4
sim 0 decay --stop-time 0 --output zero.csv
lines zero.csv 2

# parameter errors: exit 1
sim 1 decay --param kk=2
has stderr "sim: error: unknown parameter 'kk'"
has stderr "did you mean 'k'"
sim 1 decay --param K=2
has stderr "did you mean 'k'"
sim 1 decay --param y=2
has stderr "variable"
sim 1 decay --param k2=5
has stderr "computed from other parameters"
has stderr "2*k"
sim 1 decay --param n=4
has stderr "structural"
has stderr "rebuild"
sim 1 decay --param c=1
has stderr "constant"
sim 1 decay --param k=abc
has stderr "invalid value 'abc'"
sim 1 decay --param k=
sim 1 decay --param k
has stderr "NAME=VALUE"

# option errors: exit 1
sim 1 decay --interval -0.1
has stderr "interval"
sim 1 decay --interval 0
sim 1 decay --start-time 2 --stop-time 1
has stderr "before the start time"
sim 1 decay --bogus
has stderr "unknown option '--bogus'"
sim 1 decay --stop-time
has stderr "needs a value"
sim 1 decay --stop-time 1x
sim 1 decay --quiet=1
sim 1 decay --solver euler
has stderr "unknown solver 'euler'"
sim 1 decay --step 0
sim 1 decay --tolerance -1
sim 1 decay --tolerance 1
has stderr "between 0 and 1"
# impossible output grids: refused before the file is created
sim 1 decay --stop-time 1e15 --interval 1e-4 --output grid.csv
has stderr "too many"
[ -e "$out/grid.csv" ] && fail "grid.csv created" || ok
sim 1 decay --interval 1e-300
sim 1 decay --start-time -1e308 --stop-time 1e308
has stderr "too large"
sim 1 decay --start-time 1e6 --stop-time 1000001 --interval 1e-11
has stderr "resolution"
sim 1 decay positional
sim 1 decay --output /nonexistent-dir/x.csv

# a file-size limit: exit 2 (not SIGXFSZ), the file ends in a whole row, the message counts them
(cd "$out" && ulimit -f 16 && ./decay --stop-time 1000 --interval 0.01 --output limited.csv \
    >stdout 2>stderr)
got=$?
[ "$got" -eq 2 ] && ok || fail "decay under ulimit -f: exit $got, expected 2"
has stderr "the file size limit is reached; it holds the header and"
[ "$(tail -c 1 "$out/limited.csv" | od -An -c | tr -d ' ')" = '\n' ] && ok || fail "limited.csv: partial row"
rows=$(($(wc -l <"$out/limited.csv") - 1))
has stderr "holds the header and $rows whole rows"
grep -qE 'runtime error:|Sanitizer' "$out/stderr" && fail "sanitizer report under ulimit -f" || ok

# the algebraic loop model
sim 0 loop --output loop.csv
lines loop.csv 22
near loop.csv 2 0.1353352832366127 1e-5
near loop.csv 5 0.01831563888873418 1e-6

# failure mid-run: exit 2, rows up to t = 0.5 kept, a message on stderr
for solver in dopri5 rk4; do
    for mode in 0 1 2; do
        sim 2 fail --solver $solver --param mode=$mode --output fail.csv
        lines fail.csv 7
        near fail.csv 1 0.5 0
        has stderr "sim: error:"
        has stderr "up to t=0.5"
    done
done
has stderr "discarding at t=0.5"
# DISCARD messages are only quoted in the final error, never printed as such
[ "$(grep -c 'discarding' "$out/stderr")" -eq 1 ] && ok || fail "DISCARD messages printed"
sim 2 fail --param mode=1 --output fail.csv
has stderr "state 'x'"
has stderr "step size too small"
sim 2 fail --param t_fail=-1 --output fail0.csv
lines fail0.csv 1

# events: the CLI side (exit status, messages, --stats); the numbers are in test_events.c
sim 0 ball --quiet --output ball.csv --stats
has stderr "state events          "
has stderr "time events           0"
sim 0 decay --stats --output decay_stats.csv
has stderr "state events          0"
sim 2 ball --stop-time 10 --output storm.csv
has stderr "event storm at t=4.06"
has stderr "the zero crossing involved: h < 0 at ball.mdl:3:10"
has stderr "keeps the results up to t=4.06"
sim 0 ball --param n_stop=2 --output stop.csv
has stderr "terminate: enough bounces"
has stderr "terminate() at t=1.17"
near stop.csv 6 2 0
sim 2 ball --param n_assert=1 --output assert.csv
has stderr "assertion bounces < n_assert failed"
near assert.csv 1 0.451523640986 1e-9
sim 2 ball --param h_min=0.9 --output assert1.csv
lines assert1.csv 3
sim 2 ball --param h_min=1 --output assert0.csv
has stderr "assertion h > h_min failed at t=0"
lines assert0.csv 1
sim 0 sampled --param period=0.001 --stop-time 10 --interval 1 --stats --output khz.csv
has stderr "time events           10000"
lines khz.csv 20002
sim 0 ball --help
has stdout "terminate()"

echo "runtime tests${label:+ ($label)}: $checks passed, $fails failed"
[ "$fails" -eq 0 ]
