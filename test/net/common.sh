# Set-up shared by the loopback scripts in test/net (sourced after BIN and SRC are set):
#   net_setup NAME     the shared data (exit 77 without 7-Scenes), a work folder $W removed at exit
#                      (KEEP=1 keeps it), $PIDS killed at exit, three free ports $PS $P1 $P2,
#                      certificates for the server and robots 1, 2 in $W/certs;
#   log MSG...         "[NAME] MSG";  tls WHO   the --tls-* flags of WHO (server, 1, 2);
#   show_log FILE      its last lines, and the call stack of a fatal signal resolved to functions.
net_setup() {
  NET_NAME=$1
  DATA=${MAPFUSE_DATA:-$SRC/../shared/data}
  if [[ ! -d $DATA/7scenes-redkitchen ]]; then
    echo "SKIP: 7scenes-redkitchen not under $DATA (set MAPFUSE_DATA)"
    exit 77
  fi
  export MAPFUSE_DATA=$DATA
  W=$(mktemp -d "${TMPDIR:-/tmp}/mapfuse-$NET_NAME-XXXXXX")
  PIDS=()
  trap net_cleanup EXIT
  PS=$(free_port); P1=$(free_port); P2=$(free_port)
  "$BIN" certs --out "$W/certs" --robots 1,2 >/dev/null
}
net_cleanup() {
  for p in "${PIDS[@]}"; do kill "$p" 2>/dev/null || true; done
  wait 2>/dev/null || true
  [[ ${KEEP:-0} == 1 ]] || rm -rf "$W"
}
log() { echo "[$NET_NAME.sh] $*"; }
free_port() { python3 -c 'import socket; s=socket.socket(); s.bind(("127.0.0.1",0)); print(s.getsockname()[1])'; }
tls() { echo --tls-ca "$W/certs/ca.pem" --tls-cert "$W/certs/$1.pem" --tls-key "$W/certs/$1.key"; }
show_log() {
  tail -n "${2:-40}" "$1"
  grep -q "^mapfuse: fatal signal" "$1" || return 0
  command -v addr2line >/dev/null || return 0
  echo "[$NET_NAME.sh] call stack of $(basename "$1"), resolved:"
  sed -n '/^mapfuse: fatal signal/,$p' "$1" | grep -o "mapfuse(+0x[0-9a-f]*)" | grep -o "0x[0-9a-f]*" |
    while read -r a; do addr2line -f -C -i -e "$BIN" "$a" | paste -sd ' '; done
}
