# Set-up shared by the loopback scripts in test/net (sourced after BIN and SRC are set):
#   require_data       the shared data (exit 77 without 7-Scenes) in $MAPFUSE_DATA;
#   net_setup NAME [N] require_data, a work folder $W removed at exit
#                      (KEEP=1 keeps it), $PIDS killed at exit, free ports $PS (server) and
#                      ${PORT[1]}..${PORT[N]} (robots; N = 2 by default, also $P1 $P2),
#                      certificates for the server and robots 1..N in $W/certs;
#   log MSG...         "[NAME] MSG";  tls WHO   the --tls-* flags of WHO (server, 1, 2);
#   show_log FILE      its last lines, and the call stack of a fatal signal resolved to functions.
# The shared data ($MAPFUSE_DATA, default ../shared/data beside the source), exported; exit 77
# (ctest: skipped) without the 7-Scenes kitchen.
require_data() {
  DATA=${MAPFUSE_DATA:-$SRC/../shared/data}
  if [[ ! -d $DATA/7scenes-redkitchen ]]; then
    echo "SKIP: 7scenes-redkitchen not under $DATA (set MAPFUSE_DATA)"
    exit 77
  fi
  export MAPFUSE_DATA=$DATA
}
net_setup() {
  NET_NAME=$1
  require_data
  W=$(mktemp -d "${TMPDIR:-/tmp}/mapfuse-$NET_NAME-XXXXXX")
  PIDS=()
  trap net_cleanup EXIT
  local n=${2:-2} r ids=() ports
  # All ports from one call, each socket held until all are bound: no port comes twice.
  read -r -a ports <<<"$(free_ports $((n + 1)))"
  PS=${ports[0]}
  PORT=()
  for ((r = 1; r <= n; ++r)); do PORT[r]=${ports[r]}; ids+=("$r"); done
  P1=${PORT[1]} P2=${PORT[2]}
  "$BIN" certs --out "$W/certs" --robots "$(IFS=,; echo "${ids[*]}")" >/dev/null
}
net_cleanup() {
  for p in "${PIDS[@]}"; do kill "$p" 2>/dev/null || true; done
  wait 2>/dev/null || true
  [[ ${KEEP:-0} == 1 ]] || rm -rf "$W"
}
log() { echo "[$NET_NAME.sh] $*"; }
# The --peers value of robot R among robots 1..N: every other robot at its port.
peers_of() {
  local r=$1 n=$2 i out=()
  for ((i = 1; i <= n; ++i)); do ((i == r)) || out+=("$i=127.0.0.1:${PORT[i]}"); done
  (IFS=,; echo "${out[*]}")
}
free_ports() {
  python3 -c 'import socket, sys
s = [socket.socket() for _ in range(int(sys.argv[1]))]
for x in s: x.bind(("127.0.0.1", 0))
print(" ".join(str(x.getsockname()[1]) for x in s))' "$1"
}
tls() { echo --tls-ca "$W/certs/ca.pem" --tls-cert "$W/certs/$1.pem" --tls-key "$W/certs/$1.key"; }
show_log() {
  tail -n "${2:-40}" "$1"
  grep -q "^mapfuse: fatal signal" "$1" || return 0
  command -v addr2line >/dev/null || return 0
  echo "[$NET_NAME.sh] call stack of $(basename "$1"), resolved:"
  sed -n '/^mapfuse: fatal signal/,$p' "$1" | grep -o "mapfuse(+0x[0-9a-f]*)" | grep -o "0x[0-9a-f]*" |
    while read -r a; do addr2line -f -C -i -e "$BIN" "$a" | paste -sd ' '; done
}
