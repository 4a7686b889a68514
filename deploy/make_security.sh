#!/usr/bin/env bash
# Creates DDS Security credentials for a swarmsim run of up to N robots in DIR (deploy/README.md,
# "DDS Security"): a CA (identity and permissions CA at once), an ECDSA P-256 key and
# certificate for the world server, the comm bridge and agents 0..N-1, the domain governance
# and one permissions document per participant, all signed by the CA (S/MIME). Agent k may
# write only robot k's command topic and read only robot k's frame topic.
#
#   deploy/make_security.sh DIR N [--days D]
#
# DIR must not hold a CA yet (nothing is overwritten). Private keys are mode 600; give each host
# only the files of the processes it runs (ca.pem, governance.p7s, NAME.pem, NAME.key,
# permissions_NAME.p7s). Never commit them.
set -euo pipefail

usage() { echo "usage: $0 DIR N [--days D]" >&2; exit 2; }
(($# >= 2)) || usage
dir=$1
n=$2
days=3650
shift 2
while (($#)); do
  case $1 in
    --days) days=${2:?}; shift 2 ;;
    *) usage ;;
  esac
done
[[ $n =~ ^[0-9]+$ ]] && ((n >= 1 && n <= 8192)) || { echo "make_security: N must be 1..8192" >&2; exit 2; }
[[ $days =~ ^[0-9]+$ ]] && ((days >= 1)) || { echo "make_security: --days must be a positive integer" >&2; exit 2; }
command -v openssl >/dev/null || { echo "make_security: openssl not found (deploy/install_deps.sh)" >&2; exit 1; }
mkdir -p "$dir"
[[ -e $dir/ca.key ]] && { echo "make_security: $dir already holds a CA (ca.key); use an empty directory" >&2; exit 1; }
umask 077

# The DDS domains the documents cover (swarmsim uses 0..57).
readonly domains='<domains><id_range><min>0</min><max>230</max></id_range></domains>'
readonly not_before=$(date -u +%Y-%m-%dT%H:%M:%S)
readonly not_after=$(date -u -d "+${days} days" +%Y-%m-%dT%H:%M:%S)
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT

ec_key() { openssl genpkey -algorithm EC -pkeyopt ec_paramgen_curve:P-256 -out "$1" 2>/dev/null; }
# Subjects are one common name each, so that the permissions' subject_name needs no RDN order.
subject() { echo "/CN=swarmsim $1"; }
sign() { openssl smime -sign -in "$1" -text -out "$2" -signer "$dir/ca.pem" -inkey "$dir/ca.key"; }

ec_key "$dir/ca.key"
openssl req -x509 -new -key "$dir/ca.key" -subj "/CN=swarmsim CA" -days "$days" -sha256 \
  -addext basicConstraints=critical,CA:TRUE -addext keyUsage=critical,keyCertSign,cRLSign,digitalSignature \
  -out "$dir/ca.pem"

cat > "$work/leaf.ext" <<EXT
basicConstraints=critical,CA:FALSE
keyUsage=critical,digitalSignature,keyAgreement
EXT

# identity NAME: NAME.key and NAME.pem, signed by the CA.
identity() {
  ec_key "$dir/$1.key"
  openssl req -new -key "$dir/$1.key" -subj "$(subject "$1")" -out "$work/$1.csr"
  openssl x509 -req -in "$work/$1.csr" -CA "$dir/ca.pem" -CAkey "$dir/ca.key" -CAcreateserial \
    -CAserial "$work/ca.srl" -days "$days" -sha256 -extfile "$work/leaf.ext" -out "$dir/$1.pem" 2>/dev/null
}

# topics T...: a <topics> element.
topics() {
  local t out="<topics>"
  for t in "$@"; do out+="<topic>$t</topic>"; done
  echo "$out</topics>"
}

# permissions NAME PUBLISH SUBSCRIBE: permissions_NAME.xml and its signed permissions_NAME.p7s.
permissions() {
  cat > "$dir/permissions_$1.xml" <<XML
<?xml version="1.0" encoding="UTF-8"?>
<dds xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance"
     xsi:noNamespaceSchemaLocation="http://www.omg.org/spec/DDS-SECURITY/20170901/omg_shared_ca_permissions.xsd">
  <permissions>
    <grant name="$1">
      <subject_name>CN=swarmsim $1</subject_name>
      <validity><not_before>$not_before</not_before><not_after>$not_after</not_after></validity>
      <allow_rule>
        $domains
        <publish>$2</publish>
        <subscribe>$3</subscribe>
      </allow_rule>
      <default>DENY</default>
    </grant>
  </permissions>
</dds>
XML
  sign "$dir/permissions_$1.xml" "$dir/permissions_$1.p7s"
}

# Governance: only authenticated participants with valid permissions join; every topic is
# access-controlled; discovery, liveliness and every topic's submessages are encrypted and
# authenticated (AES-GCM: nobody without the session keys reads, injects or alters them).
# rtps_protection_kind stays NONE: with it, Fast DDS 2.9 aborts on its first announcement
# (SecurityManager::encode_rtps_message asserts a non-empty receiver list, and Debian's build
# keeps assertions).
cat > "$dir/governance.xml" <<XML
<?xml version="1.0" encoding="UTF-8"?>
<dds xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance"
     xsi:noNamespaceSchemaLocation="http://www.omg.org/spec/DDS-SECURITY/20170901/omg_shared_ca_governance.xsd">
  <domain_access_rules>
    <domain_rule>
      $domains
      <allow_unauthenticated_participants>false</allow_unauthenticated_participants>
      <enable_join_access_control>true</enable_join_access_control>
      <discovery_protection_kind>ENCRYPT</discovery_protection_kind>
      <liveliness_protection_kind>ENCRYPT</liveliness_protection_kind>
      <rtps_protection_kind>NONE</rtps_protection_kind>
      <topic_access_rules>
        <topic_rule>
          <topic_expression>*</topic_expression>
          <enable_discovery_protection>true</enable_discovery_protection>
          <enable_liveliness_protection>true</enable_liveliness_protection>
          <enable_read_access_control>true</enable_read_access_control>
          <enable_write_access_control>true</enable_write_access_control>
          <metadata_protection_kind>ENCRYPT</metadata_protection_kind>
          <data_protection_kind>NONE</data_protection_kind>
        </topic_rule>
      </topic_access_rules>
    </domain_rule>
  </domain_access_rules>
</dds>
XML
sign "$dir/governance.xml" "$dir/governance.p7s"

# The topic names of idl/include/swarm/idl/participant.h (idl::topics).
identity world
permissions world \
  "$(topics swarm/run_config swarm/run_status swarm/join_reply swarm/world_state 'swarm/frame/*')" \
  "$(topics swarm/join_request 'swarm/command/*' swarm/link_rejections swarm/deliveries)"
identity bridge
permissions bridge "$(topics swarm/deliveries)" \
  "$(topics swarm/run_config swarm/run_status swarm/world_state)"
for ((k = 0; k < n; ++k)); do
  identity "agent_$k"
  permissions "agent_$k" "$(topics swarm/join_request "swarm/command/$k" swarm/link_rejections)" \
    "$(topics swarm/run_config swarm/run_status swarm/join_reply "swarm/frame/$k")"
done
chmod 644 "$dir"/*.pem "$dir"/*.xml "$dir"/*.p7s
echo "make_security: credentials for world, bridge and agents 0..$((n - 1)) in $dir"
