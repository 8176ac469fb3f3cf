#!/usr/bin/env bash
# Fails when docs/plugins.md's table misses a stage type that `mapfuse describe` lists (the
# registry is the source). Usage: plugins_table.sh MAPFUSE_BINARY PLUGINS_MD
set -euo pipefail
bin=$1
doc=$2
listing=$("$bin" describe)
missing=0
iface=""
while IFS= read -r line; do
  if [[ $line =~ ^([a-z_0-9]+):$ ]]; then
    iface=${BASH_REMATCH[1]}
  elif [[ $line =~ ^\ \ ([a-z_0-9]+)\ -\  && -n $iface ]]; then
    type=${BASH_REMATCH[1]}
    row=$(grep -E "^\| \`$iface\` \|" "$doc" || true)
    if [[ -z $row ]]; then
      echo "plugins.md: no row for interface '$iface' (type '$type')"
      missing=1
    elif [[ $row != *"\`$type\`"* ]]; then
      echo "plugins.md: the '$iface' row does not list '$type'"
      missing=1
    fi
  fi
done <<<"$listing"
[[ $missing == 0 ]] || { echo "plugins.md: add the types above (mapfuse describe lists them)"; exit 1; }
echo "plugins.md lists every stage type of mapfuse describe"
