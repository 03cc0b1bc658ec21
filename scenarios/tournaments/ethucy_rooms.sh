#!/bin/sh
# Imports the ten rooms of scenarios/tournaments/ethucy.toml: two 30 s segments of each benchmark
# test scene, starting at 80% and 90% of its duration. Those times were never trained on: the
# planner's model (`sds train ethucy`) saw each scene's first 70% and validated on the next 10%.
# Usage: sh scenarios/tournaments/ethucy_rooms.sh [SDS] (run from the repository root; SDS
# defaults to `sds`; add `--data-dir DIR` through the SDS_ARGS variable).
set -e
SDS=${1:-sds}
D=scenarios/data/ethucy
imp() { $SDS $SDS_ARGS import ethucy "$D/$1" --room "$2" --scale 25 --from "$3" --duration 30; }
imp biwi_eth.txt      eth-a   371
imp biwi_eth.txt      eth-b   418
imp biwi_hotel.txt    hotel-a 578
imp biwi_hotel.txt    hotel-b 650
imp students001.txt   univ-a  142
imp students001.txt   univ-b  159
imp crowds_zara01.txt zara1-a 288
imp crowds_zara01.txt zara1-b 324
imp crowds_zara02.txt zara2-a 336
imp crowds_zara02.txt zara2-b 378
