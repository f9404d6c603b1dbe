#!/usr/bin/env bash
# Run a command while capturing UDP on every non-loopback interface, and fail if any
# packet other than DNS/NTP/mDNS left the machine: DDS discovery and data must stay on
# loopback (ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST). Needs root and tcpdump; without
# them it says so and only runs the command.
#   scripts/no-network.sh make test
set -uo pipefail
ifaces=$(ip -o link show 2>/dev/null | awk -F': ' '$2 != "lo" && $0 ~ /state UP/ {print $2}' | cut -d@ -f1)
if ! command -v tcpdump >/dev/null || [ "$(id -u)" != 0 ] || [ -z "$ifaces" ]; then
  echo "no-network: tcpdump, root or an interface missing: not capturing" >&2
  exec "$@"
fi
dir=$(mktemp -d)
pids=()
for i in $ifaces; do
  tcpdump -i "$i" -n -l 'udp and not port 53 and not port 123 and not port 5353' \
    > "$dir/$i.txt" 2> "$dir/$i.err" &
  pids+=($!)
done
sleep 1  # tcpdump needs a moment to attach before the command may send anything
"$@"
rc=$?
sleep 1
kill -INT "${pids[@]}" 2>/dev/null
wait "${pids[@]}" 2>/dev/null
leaked=$(cat "$dir"/*.txt | grep -c . )
if [ "$leaked" -gt 0 ]; then
  echo "no-network: $leaked UDP packets left the machine on $ifaces; the first:" >&2
  cat "$dir"/*.txt | head -n 5 >&2
  rc=1
else
  echo "no-network: no UDP packet left the machine on $ifaces during the run"
fi
rm -rf "$dir"
exit $rc
