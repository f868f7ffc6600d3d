#!/usr/bin/env bash
# The hardening runs, with clang (scripts/install-deps.sh installs it). Any sanitizer report,
# test failure or fuzzer crash fails the run.
#
#   asan         the whole build under AddressSanitizer + UndefinedBehaviorSanitizer (leaks
#                checked), every GoogleTest suite under it, then each libFuzzer target for
#                FUZZ_SECONDS (default 30) from its seed corpus in tests/fuzz/corpus.
#                                                                    build dir: build-asan
#   asan-server  the same for the server's suites (label "server") and the fuzz targets only.
#   tsan         the server and its suites under ThreadSanitizer.    build dir: build-tsan
#                Debian's Abseil and gRPC are not built with TSan: scripts/tsan.supp names
#                their frames (see README, Security).
#   ci, all      asan, then tsan (what .ci/run runs after the tests)
#
# The ASan build is -O2 with Eigen's and CGAL's own assertions off (EIGEN_NO_DEBUG, CGAL_NDEBUG,
# as in the release build): at -O1 with them on the numerical suites ran 15 to 40 times slower
# than release; at -O2 with Eigen's on, perf put two thirds of one test's time in its
# bounds-checked coefficient access (that test: 107 s, 40 s without). ASan still checks every
# access against its allocation. libFuzzer's coverage instrumentation is on the sources the fuzz
# targets drive only (COVPLAN_FUZZ in CMakeLists.txt): on every unit it cost another factor 2.7.
#
# Usage: bash scripts/sanitize.sh [asan|asan-server|tsan|ci|all]   (default all)
set -euo pipefail
cd "$(dirname "$0")/.."
mode=${1:-all}
seconds=${FUZZ_SECONDS:-30}
jobs=$(nproc)
stamp() { echo "sanitize: $* ($(date -u +%H:%M:%S))"; }

# Clang's thread-safety analysis runs in both builds (-Wthread-safety, warnings as errors).
configure() {  # build dir, compile flags, link flags, extra cmake arguments...
  local dir=$1 flags=$2 link=$3
  shift 3
  CC=clang CXX=clang++ cmake -S . -B "$dir" -G Ninja -DCMAKE_BUILD_TYPE=None -DCOVPLAN_BUILD_BENCH=OFF \
    -DCOVPLAN_WERROR=ON -DCMAKE_CXX_FLAGS="$flags" -DCMAKE_EXE_LINKER_FLAGS="$link" \
    -DCMAKE_SHARED_LINKER_FLAGS="$link" "$@" > /dev/null
}

# The server's suites and what they run (the binary for the process and fault tests).
server_targets=(covplan-server server_test server_target_worker_test server_e2e_test server_hostile_test server_security_test
                server_binary_test server_fault_test)
fuzz_targets=(geojson mesh_io density http_request drive_report report_body drive_stream)
# Left out of both sanitized server runs: the 1,000-stream probe test (its 1,100 connections must
# all be served within 10 s, which the sanitizers' slowdown decides, not the server), the density
# updates' frame gap (three periods of a 64-agent session, a latency figure), the kinematic fleet
# on the binary (26 s of frames at their rate; its parts run under the sanitizers in
# SessionKinematicsTest, SessionReportTest's restart and ServerBinaryTest's kill -9) and the
# end-to-end suite's PostgreSQL re-run.
server_excluded='HostileTest.HeldStreamsAndSlowClientsDoNotStarveTheProbes|SessionReportTest\.DensityUpdatesAreBuiltBesideTheRunningSession|FleetKinematicsTest\.|\.postgresql$'
# Left out of the ASan run of the numerical suites (the release suite runs them): tests that
# repeat, at a larger scale, code that other tests run under ASan. The search at K* = 300 (the
# same search as at 30), 64 live agents (the same dynamics as 4 and 16), the 24 plans of the slit
# corpus (SlitPlan's other tests, SlitLiveTest and the CLI's and the server's plans on the campus
# drive the same code): 79, 85 and 270 s under ASan (2026-12-23). Then, measured in the clean-clone
# run of de6219b (2026-12-23, 1,172 s of test time in 610 s): plans on sites with narrow parts
# (91 s; WorldTarget's courtyards and the server's driveway session run them), a live session into
# a driveway against the brute force (89 s; the server's SessionsTest.AgentsDriveIntoADriveway runs
# the same session, GeneratedCourtyards the same brute force), generated driveways against the
# brute force (38 s; the courtyards' twin stays), the slit order test's bit-identical plans (38 s;
# the other SlitPlan tests plan the same way), the balance to the last digits (38 s; every plan
# balances the same way) and the sectorial paths at the speed limit (41 s; SlitPlan's strategies
# test records paths at a limit through the same recorder). Then, in the clean-clone run of 5add0b2
# (2026-12-24, 2734 s in all): the live session up the bays of a site with several obstacles (89 s;
# SessionsTest.AgentsDriveIntoADriveway drives a live session through a narrow part, and the deep
# bays' plan test, which stays, cuts the same parts off a slit map) and the computed search's
# refinement on the warehouse (46 s; every plan under ASan runs the same refinement). Then, in the
# clean-clone run of 42d41c9 (2026-12-24, 691 s of ASan numerical suites): the crowded driveway's
# separation (129 s; KeepApart runs under ASan in SetpointTracker's tests and every server
# session, and the driveway's world target in WorldTarget.TheDrivewaysFarEnd...), targets searched
# on another thread (37 s; TargetWorker's test runs the same search under ASan in the server run),
# the sector dynamics' convergence to the centroids (49 s; SectorDynamics' other tests and every
# live and planned session step the same dynamics) and the strategies that move agents in the
# annulus round the racks (42 s; SlitLiveTest's annulus placement and the CLI's plans on the
# warehouse run the same strategies), a narrow peak's plan (31 s; BalancedBars' narrow peak splits
# the same density under ASan) and the live dynamics' report and density change (30 s; the
# server's SessionsTest.DensityUpdateRebalancesTheBars drives the same under ASan).
asan_excluded='Planner\.ANarrowPeakIsBalancedWithBarsInCyclicOrder|LiveCoverageTest\.ReportMovesTheAgentAndTheNewDensityMovesTheBars|WorldTarget\.ACrowdedDrivewayKeepsRobotsApart|LiveCoverageTest\.TargetsSearchedElsewhereAreTheTargetsSearchedHere|SectorDynamics\.AgentsReachTheirCentroidsAndStayInTheAnnulus|SlitPlan\.StrategiesThatMoveAgentsInTheAnnulusGoRoundTheObstaclesInTheSite|SlitLiveTest\.AgentsGoUpTheDeepBaysOfASiteWithSeveralObstacles|SlitPlan\.TheComputedSearchsRefinementStaysInTheBestMembersBasin|Planner\.TheSearchAgreesWithOneTenTimesLonger|LiveCoverageTest\.SixtyFourAgentsRebalanceInBoundedTime|SlitPlan\.ACorpusOfSitesWithSeveralObstaclesIsBalancedInTheSite|Planner\.SitesWithNarrowPartsArePlannedAndBalanced|WorldTarget\.ALiveSessionDrivesIntoTheDrivewayToTheBruteForceBest|WorldTarget\.GeneratedDrivewaysAgreeWithTheBruteForce|SlitPlan\.TheOrderTheObstaclesAreListedInChangesNothing|BalancedBars\.EveryWorkloadIsEqualToTheLastDigits|Planner\.SectorialPathsStayInTheFreeSpaceAtTheSpeedLimit'
# The server's suites run two at a time, but these alone, after them: each bounds a time the
# product promises (a drained or killed replica's session on another within 1 or 3 s, 20 frames at
# 20 Hz in under 3 s, a header trickle cut within 2.5 s), and a second sanitized test process
# beside it is not what it measures (a drain's hand-over took 1.26 s under ASan beside another).
server_serial='ReplicasTest\.|SessionsTest\.WatchStreamsNumberedFullStateFramesAtTheRate|HostileTest\.SlowHeaders'

# The longest tests first, so that none runs alone at the end: ctest orders by the cost data of
# earlier runs, which a clean build directory has none of. Seconds measured under ASan beside
# another test (2026-12-22); every test not named costs 0 and follows.
seed_costs() {  # build dir
  mkdir -p "$1/Testing/Temporary"
  cat > "$1/Testing/Temporary/CTestCostData.txt" <<'COSTS'
FaultTest.KillNineDuringUploadsBuildsAndUpdatesLosesNothingAcknowledged 1 84
SessionsTest.AgentsDriveIntoADrivewayToTheWorkAtItsEnd 1 32
SessionsTest.AnUpdateTheStoreRefusesChangesNothing 1 25
ResumeTest.StartupWorkRunsBehindOpenPorts 1 25
LonLatTest.ASiteInLongitudeLatitudeIsPlannedAndDrivenInIt 1 13
FleetTest.SimulatedFleetGetsFollowableSetpoints 1 13
SessionsTest.DensityUpdateRebalancesTheBars 1 11
FleetTest.PlansKeepTheRobotRadiusFromEveryWall 1 9
TargetWorker.GivesWhatTheSearchGivesHereAndTheNewestRequestWins 1 8
SessionsTest.ACreationRetriedWithItsRequestIdIsOneSession 1 8
---
COSTS
}

server_suites() {  # build dir [more to leave out]: the server's suites, two at a time, then the timed ones alone
  local excluded=${server_excluded}${2:+|$2}
  seed_costs "$1"
  ctest --test-dir "$1" --output-on-failure -j "$jobs" --timeout 900 -L server -E "${excluded}|${server_serial}"
  ctest --test-dir "$1" --output-on-failure -j 1 --timeout 900 -L server -R "${server_serial}" -E "${excluded}"
}

# Left out of the ASan+UBSan server run only: the server out of descriptors. UBSan's vptr check
# reads memory through a pipe it makes, which a process with no descriptor left cannot: it reports
# a valid object as one with an invalid vptr and halts (CI rehearsal, 2026-12-24). The release and
# TSan runs hold the test.
asan_server_excluded='ServerBinaryTest\.OutOfDescriptors'


run_asan() {  # "all" or "server"
  local build=build-asan start scope=$1
  stamp "asan: building ($scope)"
  configure "$build" "-O2 -DEIGEN_NO_DEBUG -DCGAL_NDEBUG -gline-tables-only -fno-omit-frame-pointer -fsanitize=address,undefined -fno-sanitize-recover=undefined" \
    "-fsanitize=address,undefined" -DCOVPLAN_FUZZ=ON
  if [[ $scope == all ]]; then
    cmake --build "$build" -j "$jobs"
  else
    cmake --build "$build" -j "$jobs" --target "${server_targets[@]}" "${fuzz_targets[@]/%/_fuzz}"
  fi
  # Leaks are checked too; the suppressions name third-party singletons that live to the exit.
  export ASAN_OPTIONS="detect_leaks=1:abort_on_error=1:strict_string_checks=1:detect_stack_use_after_return=1"
  export LSAN_OPTIONS="suppressions=$PWD/scripts/lsan.supp:print_suppressions=0"
  export UBSAN_OPTIONS="print_stacktrace=1:halt_on_error=1"
  stamp "asan: the $scope test suites"
  start=$(date +%s)
  # The server's suites after the rest: their hang guards and the timed tests are for a machine
  # not also running a numerical suite under ASan (beside one, /healthz's median was 68 ms
  # against its 50).
  if [[ $scope == all ]]; then
    ctest --test-dir "$build" --output-on-failure -j "$jobs" --timeout 900 -LE 'server|browser' -E "$asan_excluded"
  fi
  # The 1,000-stream probe test's bound (a /healthz median under 50 ms) is a latency figure, and
  # the release suite holds it; under ASan it measured 5 to 12 ms alone (5 runs, 2026-12-17) but
  # 63 ms once in a CI run with nothing beside it, so here, as under TSan, it is left out.
  # The end-to-end suite runs once, on the SQLite store: its re-run on PostgreSQL (".postgresql")
  # differs only in the store, whose libpq code runs here in server_test (PostgresStore.*) and in
  # the suites that are on PostgreSQL only (SharedStoreTest, ReplicasTest); the release suite runs
  # both.
  server_suites "$build" "$asan_server_excluded"
  stamp "asan: the $scope test suites clean under ASan+UBSan in $(( $(date +%s) - start )) s"

  # Two fuzz targets at a time (each is one process on one core): the same seconds each, in half
  # the wall time.
  local pids=() names=()
  for target in "${fuzz_targets[@]}"; do
    fuzz_one "$build" "$target" &
    pids+=($!)
    names+=("$target")
    if (( ${#pids[@]} == 2 )); then
      wait_fuzz pids names
    fi
  done
  wait_fuzz pids names
}

fuzz_one() {  # build dir, target: runs it from its seed corpus; its log in the build dir
  local build=$1 target=$2
  local corpus="$build/fuzz-corpus/$target" log="$build/fuzz-$target.log"
  mkdir -p "$corpus"
  # -timeout above the HTTP target's own hang guard (2 minutes: a request may be a plan).
  "$build/tests/fuzz/${target}_fuzz" -max_total_time="$seconds" -max_len=16384 -timeout=180 -rss_limit_mb=4096 \
    -print_final_stats=1 -artifact_prefix="$build/fuzz-$target-" "$corpus" "tests/fuzz/corpus/$target" > "$log" 2>&1
}

wait_fuzz() {  # names of the arrays of pids and target names: waits for each, reports, empties both
  local -n ps=$1 ns=$2
  local i runs log failed=0
  for i in "${!ps[@]}"; do
    log="build-asan/fuzz-${ns[$i]}.log"
    if ! wait "${ps[$i]}"; then
      tail -n 60 "$log"
      echo "sanitize: fuzz target ${ns[$i]} failed (reproducer: $PWD/build-asan/fuzz-${ns[$i]}-crash-*)"
      failed=1
      continue
    fi
    runs=$(grep -o 'stat::number_of_executed_units: *[0-9]*' "$log" | grep -o '[0-9]*$' || echo "?")
    stamp "fuzz ${ns[$i]}: $runs executions in $seconds s, no crash"
  done
  ps=()
  ns=()
  if (( failed )); then exit 1; fi
}

run_tsan() {
  local build=build-tsan start
  stamp "tsan: building the server and its suites"
  configure "$build" "-O1 -gline-tables-only -fno-omit-frame-pointer -fsanitize=thread" "-fsanitize=thread"
  cmake --build "$build" -j "$jobs" --target "${server_targets[@]}"
  export TSAN_OPTIONS="halt_on_error=1:second_deadlock_stack=1:suppressions=$PWD/scripts/tsan.supp"
  stamp "tsan: the server suites"
  start=$(date +%s)
  # The suites built above: label "server" (tests/CMakeLists.txt), two at a time and the timed
  # ones alone (server_suites). The 1,000-stream load test is left out: TSan's slowdown, not the
  # server, decides whether 1,000 streams open in 10 s. The PostgreSQL re-run of the end-to-end
  # suite is left out as under ASan (the same server code on another store; the store's own
  # suites run).
  server_suites "$build"
  stamp "tsan: the server suites clean under TSan in $(( $(date +%s) - start )) s"
}

case "$mode" in
  asan) run_asan all ;;
  asan-server) run_asan server ;;
  tsan) run_tsan ;;
  ci|all) run_asan all; run_tsan ;;
  *) echo "usage: bash scripts/sanitize.sh [asan|asan-server|tsan|ci|all]" >&2; exit 2 ;;
esac
