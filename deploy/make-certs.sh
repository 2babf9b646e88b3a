#!/usr/bin/env bash
# Makes the mutual-TLS material of the secure deploy: a CA, a server certificate for the router,
# and one client certificate per identity of the access-control file, the identity being the
# certificate's common name (the ACL's `cert_common_names` subjects). Also writes a ready Zenoh
# client configuration per identity (`<DIR>/<identity>.json5`).
#
# Usage: deploy/make-certs.sh [options] DIR
#   --acl FILE        access-control file whose cert_common_names are the identities
#                     (default: deploy/zenoh/router-acl.json5 next to this script)
#   --host NAME       a host name or IP address clients use to reach the router; repeatable
#                     (default: router, localhost, 127.0.0.1); goes into the router's SAN
#   --endpoint EP     router endpoint written into the client configurations
#                     (default: tls/router:7447)
#   --mount PATH      the folder DIR is mounted at where the configurations are used
#                     (default: DIR itself; compose mounts it at /etc/vitastar/tls)
#   --days N          validity of the certificates in days (default: 825)
# An existing CA in DIR is kept (and certificates it signed stay valid); the router's and the
# identities' keys and certificates are made anew. Keys are 0600, DIR 0700.
# Needs openssl (1.1.1 or later). Exit code: 0 done, 2 usage error, 1 any other failure.
set -euo pipefail

here="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
acl="$here/zenoh/router-acl.json5"
hosts=()
endpoint="tls/router:7447"
mount=""
days=825
usage() { sed -n '2,19p' "${BASH_SOURCE[0]}" | sed 's/^# \{0,1\}//' >&2; exit 2; }
while [ $# -gt 0 ]; do
  case "$1" in
    --acl) acl="${2:?}"; shift 2 ;;
    --host) hosts+=("${2:?}"); shift 2 ;;
    --endpoint) endpoint="${2:?}"; shift 2 ;;
    --mount) mount="${2:?}"; shift 2 ;;
    --days) days="${2:?}"; shift 2 ;;
    -h|--help) usage ;;
    -*) echo "make-certs.sh: unknown option $1" >&2; usage ;;
    *) break ;;
  esac
done
[ $# -eq 1 ] || usage
dir="$1"
[ ${#hosts[@]} -gt 0 ] || hosts=(router localhost 127.0.0.1)
command -v openssl >/dev/null || { echo "make-certs.sh: openssl is not installed" >&2; exit 1; }
[ -f "$acl" ] || { echo "make-certs.sh: no access-control file $acl" >&2; exit 1; }

# The identities: every name listed under cert_common_names in the ACL file.
mapfile -t ids < <(grep -o 'cert_common_names: *\[[^]]*\]' "$acl" | grep -o '"[^"]*"' | tr -d '"' | sort -u)
[ ${#ids[@]} -gt 0 ] || { echo "make-certs.sh: $acl lists no cert_common_names" >&2; exit 1; }
for id in "${ids[@]}"; do
  [[ "$id" =~ ^[A-Za-z0-9_-]+$ ]] || { echo "make-certs.sh: bad identity '$id' in $acl" >&2; exit 1; }
done

umask 077
mkdir -p "$dir"
chmod 700 "$dir"
dir="$(cd "$dir" && pwd)"
[ -n "$mount" ] || mount="$dir"

if [ ! -f "$dir/ca.pem" ] || [ ! -f "$dir/ca.key" ]; then
  openssl req -x509 -newkey ec -pkeyopt ec_paramgen_curve:prime256v1 -nodes \
    -keyout "$dir/ca.key" -out "$dir/ca.pem" -days "$((days * 2))" \
    -subj "/CN=vitastar-ca" \
    -addext "basicConstraints=critical,CA:TRUE" \
    -addext "keyUsage=critical,keyCertSign,cRLSign" 2>/dev/null
fi

# sign NAME EXTENSIONS: key NAME.key and certificate NAME.pem with CN=NAME.
sign() {
  local name="$1" ext="$2"
  openssl req -newkey ec -pkeyopt ec_paramgen_curve:prime256v1 -nodes \
    -keyout "$dir/$name.key" -out "$dir/$name.csr" -subj "/CN=$name" 2>/dev/null
  printf '%s\n' "$ext" > "$dir/$name.ext"
  openssl x509 -req -in "$dir/$name.csr" -CA "$dir/ca.pem" -CAkey "$dir/ca.key" \
    -CAcreateserial -out "$dir/$name.pem" -days "$days" -extfile "$dir/$name.ext" 2>/dev/null
  rm -f "$dir/$name.csr" "$dir/$name.ext"
}

san=""
for h in "${hosts[@]}"; do
  if [[ "$h" =~ ^[0-9.]+$ || "$h" == *:* ]]; then san+="IP:$h,"; else san+="DNS:$h,"; fi
done
sign router "basicConstraints=CA:FALSE
keyUsage=critical,digitalSignature
extendedKeyUsage=serverAuth
subjectAltName=${san%,}"

for id in "${ids[@]}"; do
  sign "$id" "basicConstraints=CA:FALSE
keyUsage=critical,digitalSignature
extendedKeyUsage=clientAuth"
  cat > "$dir/$id.json5" <<EOF
// Zenoh client configuration of the identity \`$id\` over mutual TLS (written by
// deploy/make-certs.sh; the identity is the certificate's common name).
{
  mode: "client",
  connect: { endpoints: ["$endpoint"] },
  scouting: { multicast: { enabled: false } },
  transport: {
    link: {
      rx: { max_message_size: 134348800 },
      tls: {
        root_ca_certificate: "$mount/ca.pem",
        connect_private_key: "$mount/$id.key",
        connect_certificate: "$mount/$id.pem",
        enable_mtls: true,
      },
    },
  },
}
EOF
done
rm -f "$dir/ca.srl"
chmod 600 "$dir"/*.key
echo "make-certs.sh: CA, router (${hosts[*]}) and ${#ids[@]} identities (${ids[*]}) in $dir"
