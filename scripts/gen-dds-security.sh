#!/usr/bin/env bash
# Generates a test PKI and the signed DDS Security documents for CDKF-Track with openssl, plus one
# Cyclone DDS configuration per participant (transport/security/README.md explains the setup).
#
#   scripts/gen-dds-security.sh OUT_DIR [--hosts "server client1 ..."] [--domain 0]
#       [--partition cdkf] [--days 365] [--ca-days 3650] [--org "CDKF-Track Lab"]
#       [--no-grant "name ..."] [--servers "server"] [--interface lo] [--peers "127.0.0.1 ..."]
#       [--install-dir DIR] [--rtps-protection SIGN|ENCRYPT|NONE] [--new-permissions-ca]
#       [--shared-partition]
#
# OUT_DIR afterwards:
#   ca/identity_ca_key.pem, ca/permissions_ca_key.pem   CA private keys (stay on this machine)
#   identity_ca.pem, permissions_ca.pem                 CA certificates (public, on every host)
#   <name>_key.pem, <name>_cert.pem                     a participant's identity (key is secret)
#   governance.xml / governance.p7s                     domain rules, plain / S/MIME-signed
#   permissions.xml / permissions.p7s                   one grant per name, plain / signed
#   <name>.xml                                          Cyclone config for --dds-config
#
# Idempotent: existing CAs and participant keys/certificates are kept (a certificate is re-issued
# only when it no longer verifies against the identity CA or has the wrong subject); the
# documents and configurations are regenerated and re-signed on every run, so re-running with a
# changed --hosts adds or drops grants. --new-permissions-ca replaces the permissions CA (revokes
# every permissions document signed by the old one; see the README).
# --no-grant names participants that get an identity certificate but no grant (they are refused).
# --servers names the hosts of --hosts that run cdkf-server (default "server"): only they may
# publish replies or read batches; the others are clients.
# Identities: a client's grant allows only its own partition PARTITION/<name>, so a server with
# --client-partitions knows who sent a request, answers it there, and no other client can read
# the answer; run cdkf with --identity <name>. A server's grant allows PARTITION and
# PARTITION/*. --shared-partition grants clients PARTITION instead (every client reads every
# reply; servers without --client-partitions).
# --install-dir is where the files will live on the hosts (the configs' file: paths); default
# OUT_DIR. The test PKI uses EC P-256 keys, unencrypted; keep ca/ offline in a real lab.
set -euo pipefail
shopt -u patsub_replacement 2>/dev/null || true  # '&' in ${x//a/b} replacements stays literal

die() { echo "gen-dds-security.sh: $*" >&2; exit 1; }
usage() { awk 'NR > 1 && !/^#/ { exit } NR > 1 { sub(/^# ?/, ""); print }' "$0"; exit "${1:-0}"; }

here="$(cd "$(dirname "$0")" && pwd)"
templates="$here/../transport/security"

out="" hosts="server client" servers="server" no_grant="" domain=0 partition=cdkf days=365 ca_days=3650
org="CDKF-Track Lab" interface=lo peers="" peers_set=0 install_dir="" rtps=ENCRYPT new_perm_ca=0
shared_partition=0
while [ $# -gt 0 ]; do
  case "$1" in
    -h|--help) usage 0 ;;
    --hosts) hosts="${2?--hosts needs a value}"; shift 2 ;;
    --no-grant) no_grant="${2?--no-grant needs a value}"; shift 2 ;;
    --servers) servers="${2?--servers needs a value}"; shift 2 ;;
    --domain) domain="${2?--domain needs a value}"; shift 2 ;;
    --partition) partition="${2?--partition needs a value}"; shift 2 ;;
    --days) days="${2?--days needs a value}"; shift 2 ;;
    --ca-days) ca_days="${2?--ca-days needs a value}"; shift 2 ;;
    --org) org="${2?--org needs a value}"; shift 2 ;;
    --interface) interface="${2?--interface needs a value}"; shift 2 ;;
    --peers) peers="${2?--peers needs a value}"; peers_set=1; shift 2 ;;
    --install-dir) install_dir="${2?--install-dir needs a value}"; shift 2 ;;
    --rtps-protection) rtps="${2?--rtps-protection needs a value}"; shift 2 ;;
    --new-permissions-ca) new_perm_ca=1; shift ;;
    --shared-partition) shared_partition=1; shift ;;
    -*) echo "gen-dds-security.sh: unknown option '$1'" >&2; usage 2 ;;
    *) [ -z "$out" ] || die "more than one OUT_DIR ('$out', '$1')"; out="$1"; shift ;;
  esac
done
[ -n "$out" ] || { echo "gen-dds-security.sh: OUT_DIR missing" >&2; usage 2; }

command -v openssl >/dev/null 2>&1 ||
  die "openssl not found (install it: apt-get install openssl)"
for t in governance.xml.in permissions.xml.in permissions_grant.xml.in cyclonedds-secure.xml.in; do
  [ -r "$templates/$t" ] || die "template $templates/$t missing"
done

# ---- Validate the arguments ---------------------------------------------------------------------
name_re='^[A-Za-z0-9][A-Za-z0-9._-]*$'
for h in $hosts $no_grant; do
  [[ "$h" =~ $name_re ]] || die "participant name '$h': use letters, digits, '.', '_', '-'"
  [ "${#h}" -le 64 ] || die "participant name '$h': at most 64 characters (an identity)"
done
[ -n "${hosts// /}" ] || die "--hosts is empty"
dups="$(printf '%s\n' $hosts $no_grant | sort | uniq -d | tr '\n' ' ')"
[ -z "$dups" ] || die "names given twice: $dups"
for h in $no_grant; do
  for g in $hosts; do [ "$h" != "$g" ] || die "'$h' is in both --hosts and --no-grant"; done
done
[[ "$domain" =~ ^[0-9]+$ ]] && [ "$domain" -le 230 ] || die "--domain '$domain': must be 0..230"
[[ "$days" =~ ^[1-9][0-9]*$ ]] || die "--days '$days': must be a positive integer"
[[ "$ca_days" =~ ^[1-9][0-9]*$ ]] || die "--ca-days '$ca_days': must be a positive integer"
[[ "$partition" =~ ^[A-Za-z0-9._-]+$ ]] ||
  die "--partition '$partition': use letters, digits, '.', '_', '-'"
[[ "$org" =~ ^[A-Za-z0-9\ ._-]+$ ]] || die "--org '$org': use letters, digits, spaces, '.', '_', '-'"
[[ "$interface" =~ ^[A-Za-z0-9.:_-]+$ ]] ||
  die "--interface '$interface': not an interface name or address"
case "$rtps" in
  SIGN|ENCRYPT|NONE) ;;
  *) die "--rtps-protection '$rtps': SIGN, ENCRYPT or NONE" ;;
esac
for p in $peers; do
  [[ "$p" =~ ^[A-Za-z0-9.:_-]+$ ]] || die "--peers: '$p' is not a host name or address"
done
hosts="$(echo $hosts)" no_grant="$(echo $no_grant)"
if [ "$peers_set" = 0 ] && [ "$interface" = lo ]; then peers=127.0.0.1; fi

# Cyclone splits its configuration string at ',' and the paths go into the XML unescaped.
path_re='^[A-Za-z0-9/._\ +-]+$'
[[ "$out" =~ $path_re ]] ||
  die "OUT_DIR '$out': use only letters, digits, spaces and / . _ + - (Cyclone splits paths at ',')"
if [ -n "$install_dir" ]; then
  [[ "$install_dir" == /* ]] || die "--install-dir '$install_dir' must be an absolute path"
  [[ "$install_dir" =~ $path_re ]] ||
    die "--install-dir '$install_dir': use only letters, digits, spaces and / . _ + -"
fi
mkdir -p "$out" || die "cannot create $out"
out="$(cd "$out" && pwd)"
[[ "$out" =~ $path_re ]] || die "OUT_DIR '$out': use only letters, digits, spaces and / . _ + -"
dir="${install_dir:-$out}"
dir="${dir%/}"

mkdir -p "$out/ca"
chmod 700 "$out/ca"

# ---- Certificate authorities --------------------------------------------------------------------
# new_key FILE: a new EC P-256 private key, readable only by its owner.
new_key() {
  (umask 077 && openssl genpkey -algorithm EC -pkeyopt ec_paramgen_curve:P-256 -out "$1" 2>/dev/null)
}

# make_ca FILE_STEM COMMON_NAME: keeps an existing CA, else creates a key and a self-signed cert.
make_ca() {
  local key="$out/ca/$1_key.pem" cert="$out/$1.pem"
  if [ -s "$key" ] && [ -s "$cert" ]; then
    echo "kept    $1 ($(openssl x509 -in "$cert" -noout -subject -nameopt RFC2253))"
    return
  fi
  if [ -e "$key" ] || [ -e "$cert" ]; then
    die "$1: only one of $key and $cert exists; remove the other or restore it"
  fi
  new_key "$key" || die "$1: openssl genpkey failed"
  openssl req -x509 -new -key "$key" -sha256 -days "$ca_days" -subj "/O=$org/CN=$2" \
    -out "$cert" 2>/dev/null || die "$1: openssl req -x509 failed"
  echo "created $1 (CN=$2,O=$org, $ca_days days)"
}

if [ "$new_perm_ca" = 1 ]; then
  rm -f "$out/ca/permissions_ca_key.pem" "$out/permissions_ca.pem"
fi
make_ca identity_ca "CDKF-Track Identity CA"
make_ca permissions_ca "CDKF-Track Permissions CA"

# ---- Participant identities ---------------------------------------------------------------------
subject_of() { echo "CN=$1,O=$org"; }  # as in the certificate (RFC 2253) and permissions.xml

ext="$out/ca/participant.ext"
printf '%s\n' "basicConstraints=critical,CA:FALSE" \
  "keyUsage=critical,digitalSignature,keyAgreement" "subjectKeyIdentifier=hash" \
  "authorityKeyIdentifier=keyid" > "$ext"

make_identity() {
  local h="$1" key="$out/$1_key.pem" cert="$out/$1_cert.pem" want got
  want="subject=$(subject_of "$h")"
  if [ -s "$key" ] && [ -s "$cert" ]; then
    got="$(openssl x509 -in "$cert" -noout -subject -nameopt RFC2253 2>/dev/null || true)"
    if [ "$got" = "$want" ] &&
       openssl verify -CAfile "$out/identity_ca.pem" "$cert" >/dev/null 2>&1; then
      echo "kept    $h identity ($(subject_of "$h"))"
      return
    fi
  fi
  if [ ! -s "$key" ]; then
    new_key "$key" || die "$h: openssl genpkey failed"
  fi
  openssl req -new -key "$key" -subj "/O=$org/CN=$h" 2>/dev/null |
    openssl x509 -req -CA "$out/identity_ca.pem" -CAkey "$out/ca/identity_ca_key.pem" \
      -CAserial "$out/ca/identity_ca.srl" -CAcreateserial -sha256 -days "$days" \
      -extfile "$ext" -out "$cert" 2>/dev/null || die "$h: signing the identity certificate failed"
  echo "issued  $h identity ($(subject_of "$h"), $days days)"
}

for h in $hosts $no_grant; do make_identity "$h"; done

# ---- Governance and permissions, signed by the permissions CA ----------------------------------
# fill TEMPLATE_TEXT KEY VALUE ...: replaces @KEY@ by VALUE.
fill() {
  local text="$1"
  shift
  while [ $# -gt 1 ]; do text="${text//@$1@/$2}"; shift 2; done
  printf '%s\n' "$text"
}

# sign NAME: NAME.xml -> NAME.p7s, S/MIME clear-signed as Cyclone's access control reads it (not
# -outform PEM, which it refuses).
sign() {
  openssl smime -sign -text -in "$out/$1.xml" -out "$out/$1.p7s.tmp" \
    -signer "$out/permissions_ca.pem" -inkey "$out/ca/permissions_ca_key.pem" 2>/dev/null ||
    die "signing $1.xml failed"
  mv -f "$out/$1.p7s.tmp" "$out/$1.p7s"
  openssl smime -verify -in "$out/$1.p7s" -CAfile "$out/permissions_ca.pem" -out /dev/null \
    2>/dev/null ||
    die "$1.p7s does not verify against permissions_ca.pem"
}

fill "$(cat "$templates/governance.xml.in")" DOMAIN "$domain" RTPS_PROTECTION "$rtps" \
  > "$out/governance.xml"
sign governance

not_before="$(date -u -d '-1 hour' +%Y-%m-%dT%H:%M:%S)"  # an hour of clock skew between hosts
not_after="$(date -u -d "+$days days" +%Y-%m-%dT%H:%M:%S)"
grant_template="$(cat "$templates/permissions_grant.xml.in")"
grants=""
# Roles: a server (--servers) publishes replies and reads requests and batches (and may act as a
# client); a client publishes requests and batches and reads replies. So no client can publish a
# reply (forge a server's answer) or read another client's batches.
# Partitions: a client only its own, PARTITION/<name> (its identity for a server with
# --client-partitions), unless --shared-partition; a server PARTITION and every PARTITION/<name>.
topics() { for t in "$@"; do printf '<topic>%s</topic>' "$t"; done; }
partitions() { for p in "$@"; do printf '<partition>%s</partition>' "$p"; done; }
for h in $hosts; do
  pub="$(topics cdkf_Request cdkf_FrameBatch)" sub="$(topics cdkf_Reply)"
  parts="$(partitions "$partition/$h")"
  [ "$shared_partition" = 0 ] || parts="$(partitions "$partition")"
  for s in $servers; do
    if [ "$h" = "$s" ]; then
      pub="$(topics cdkf_Reply cdkf_Request cdkf_FrameBatch)"
      sub="$(topics cdkf_Request cdkf_FrameBatch cdkf_Reply)"
      parts="$(partitions "$partition" "$partition/*")"
    fi
  done
  grants+="$(fill "$grant_template" HOST "$h" SUBJECT "$(subject_of "$h")" DOMAIN "$domain" \
    PARTITIONS "$parts" NOT_BEFORE "$not_before" NOT_AFTER "$not_after" \
    PUBLISH_TOPICS "$pub" SUBSCRIBE_TOPICS "$sub")"$'\n'
done
fill "$(cat "$templates/permissions.xml.in")" GRANTS "${grants%$'\n'}" > "$out/permissions.xml"
sign permissions

# ---- One Cyclone configuration per participant --------------------------------------------------
allow_multicast=true
peers_xml=""
if [ -n "${peers// /}" ]; then
  allow_multicast=false
  peers_xml="<Peers>"
  for p in $peers; do peers_xml+="<Peer address=\"$p\"/>"; done
  peers_xml+="</Peers>"
fi
config_template="$(cat "$templates/cyclonedds-secure.xml.in")"
if [[ "$interface" =~ ^[0-9.]+$ || "$interface" == *:* ]]; then  # an address, not a name
  config_template="${config_template//NetworkInterface name=/NetworkInterface address=}"
fi
for h in $hosts $no_grant; do
  fill "$config_template" HOST "$h" DIR "$dir" INTERFACE "$interface" \
    ALLOW_MULTICAST "$allow_multicast" PEERS "$peers_xml" > "$out/$h.xml"
done
chmod 644 "$out"/*_ca.pem "$out"/*_cert.pem "$out"/*.xml "$out"/*.p7s  # keys stay 600

granted="${hosts// /, }"
echo "gen-dds-security.sh: $out: domain $domain, partition '$partition', grants for: ${granted}"
[ -z "$no_grant" ] || echo "gen-dds-security.sh: identities without a grant: $no_grant"
if [ "$shared_partition" = 0 ]; then
  client="${hosts##* }"
  echo "gen-dds-security.sh: run e.g. cdkf-server --dds-config $dir/${servers%% *}.xml" \
    "--domain $domain --partition $partition --client-partitions"
  echo "gen-dds-security.sh: and cdkf status --dds-config $dir/$client.xml --domain $domain" \
    "--partition $partition --identity $client"
else
  echo "gen-dds-security.sh: run e.g. cdkf-server --dds-config $dir/${servers%% *}.xml" \
    "--domain $domain --partition $partition"
fi
