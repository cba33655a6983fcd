#!/bin/bash
# The 10-minute run recorded in fuzz/README.md. Run from the repository root.
# libFuzzer stops at a hard crash (a segfault in scipy.io.loadmat, see README): the loop
# restarts it on the grown work corpus until TOTAL seconds of wall time have been spent.
TOTAL=${TOTAL:-600}
mkdir -p fuzz/work_corpus fuzz/findings
start=$(date +%s)
run=0
while :; do
    left=$(( TOTAL - ($(date +%s) - start) ))
    [ "$left" -le 5 ] && break
    run=$((run + 1))
    echo "=== run $run: ${left}s left"
    LSOSLAM_FUZZ_CONTINUE=1 timeout $((left + 60)) .venv/bin/python fuzz/fuzz_readers.py \
        -timeout=10 -rss_limit_mb=4096 -max_total_time="$left" -print_final_stats=1 \
        -artifact_prefix=fuzz/findings/ \
        fuzz/work_corpus fuzz/corpus/mrclam fuzz/corpus/freiburg fuzz/corpus/victoria 2>&1 \
        | grep -v '^INFO: Instrumenting'
    echo "=== run $run exit ${PIPESTATUS[0]}"
done
echo "=== total wall time $(( $(date +%s) - start ))s in $run runs"
