#!/usr/bin/env bash
# The PKI of a secured segway loop (DDS Security, builtin plugins of Fast DDS 2.9.1):
#
#   deploy/security/make-pki.sh DIR [--domain N] [--days D]
#
# DIR/identity_ca.{pem,key}     the identity CA (authentication: builtin.PKI-DH)
# DIR/permissions_ca.{pem,key}  a separate permissions CA (access control): Fast DDS 2.9.1
#                               mishandles a single CA for both (fixed in 2.9.2)
# DIR/governance.xml, .p7s      discovery and liveliness protected (ENCRYPT), RTPS and
#                               payload encrypted (AES-GCM), unauthenticated participants refused
# DIR/<who>/cert.pem, key.pem   one identity per service: plant, controller, supervisor, observer, operator
# DIR/<who>/permissions.xml,.p7s signed by the permissions CA:
#     plant      publishes segway/state, subscribes segway/command and segway/safety
#     controller subscribes segway/state and segway/setpoint, publishes segway/command
#     supervisor subscribes segway/state and segway/command, publishes segway/safety
#     observer   subscribes to all four, publishes nothing
#     operator   publishes segway/setpoint (segway-drive), subscribes segway/safety: the only
#                identity that may drive
#
# --domain N: the domain the permissions grant (default 0; deploy/demo.sh --security makes a
# PKI for the domain it runs on). --days D: validity of certificates and permissions (365).
# Keys are EC prime256v1. The CA keys stay in DIR: keep them off the hosts in production.
set -euo pipefail
dir=${1:?usage: make-pki.sh DIR [--domain N] [--days D]}
shift
domain=0 days=365
while [ $# -gt 0 ]; do
  case "$1" in
    --domain) domain=$2; shift 2 ;;
    --days) days=$2; shift 2 ;;
    *) echo "make-pki.sh: unknown option $1" >&2; exit 2 ;;
  esac
done
command -v openssl >/dev/null || { echo "make-pki.sh: openssl is not installed (apt-get install openssl)" >&2; exit 1; }
mkdir -p "$dir"
cd "$dir"
umask 077

ca() {  # name CN
  # digitalSignature too: the permissions CA signs the governance and permissions documents
  # itself (S/MIME), and OpenSSL refuses a signer without it ("unsuitable certificate purpose").
  openssl req -x509 -newkey ec -pkeyopt ec_paramgen_curve:prime256v1 -nodes -days "$days" \
    -keyout "$1.key" -out "$1.pem" -subj "/C=XX/O=segway-rt/CN=$2" \
    -addext "basicConstraints=critical,CA:TRUE" -addext "keyUsage=critical,keyCertSign,cRLSign,digitalSignature" 2>/dev/null
}
[ -f identity_ca.pem ] || ca identity_ca "segway identity CA"
[ -f permissions_ca.pem ] || ca permissions_ca "segway permissions CA"

sign() {  # in.xml out.p7s: S/MIME signed by the permissions CA, as DDS Security wants
  openssl smime -sign -in "$1" -text -out "$2" -signer permissions_ca.pem -inkey permissions_ca.key
  openssl smime -verify -in "$2" -CAfile permissions_ca.pem -text -out /dev/null 2>/dev/null ||
    { echo "make-pki.sh: $2 does not verify against permissions_ca.pem" >&2; exit 1; }
}

now=$(date -u +%Y-%m-%dT%H:%M:%S)
until=$(date -u -d "+$days days" +%Y-%m-%dT%H:%M:%S)

# The loop's topics under the project's names and under ROS 2's (dds.ros2_naming).
topic_rule() {
  cat <<RULE
        <topic_rule>
          <topic_expression>$1</topic_expression>
          <enable_discovery_protection>true</enable_discovery_protection>
          <enable_liveliness_protection>true</enable_liveliness_protection>
          <enable_read_access_control>true</enable_read_access_control>
          <enable_write_access_control>true</enable_write_access_control>
          <metadata_protection_kind>ENCRYPT</metadata_protection_kind>
          <data_protection_kind>ENCRYPT</data_protection_kind>
        </topic_rule>
RULE
}
cat >governance.xml <<EOF
<?xml version="1.0" encoding="UTF-8"?>
<dds xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance"
     xsi:noNamespaceSchemaLocation="http://www.omg.org/spec/DDS-SECURITY/20170901/omg_shared_ca_governance.xsd">
  <domain_access_rules>
    <domain_rule>
      <domains><id>$domain</id></domains>
      <allow_unauthenticated_participants>false</allow_unauthenticated_participants>
      <enable_join_access_control>true</enable_join_access_control>
      <discovery_protection_kind>ENCRYPT</discovery_protection_kind>
      <liveliness_protection_kind>ENCRYPT</liveliness_protection_kind>
      <rtps_protection_kind>ENCRYPT</rtps_protection_kind>
      <topic_access_rules>
$(topic_rule "segway/*")
$(topic_rule "rt/segway/*")
      </topic_access_rules>
    </domain_rule>
  </domain_access_rules>
</dds>
EOF
sign governance.xml governance.p7s

# Each topic under the project's name and ROS 2's (dds.ros2_naming: rt/segway/...).
topics() { for t in "$@"; do echo "            <topic>segway/$t</topic>"; echo "            <topic>rt/segway/$t</topic>"; done; }
grant() {  # who publishes subscribes
  local who=$1 pub=$2 sub=$3 rules=""
  if [ -n "$pub" ]; then
    # shellcheck disable=SC2086
    rules+="        <allow_rule>
          <domains><id>$domain</id></domains>
          <publish>
            <topics>
$(topics $pub)
            </topics>
          </publish>
        </allow_rule>
"
  fi
  if [ -n "$sub" ]; then
    # shellcheck disable=SC2086
    rules+="        <allow_rule>
          <domains><id>$domain</id></domains>
          <subscribe>
            <topics>
$(topics $sub)
            </topics>
          </subscribe>
        </allow_rule>
"
  fi
  mkdir -p "$who"
  if [ ! -f "$who/cert.pem" ]; then
    openssl req -newkey ec -pkeyopt ec_paramgen_curve:prime256v1 -nodes -keyout "$who/key.pem" -out "$who/csr.pem" \
      -subj "/C=XX/O=segway-rt/CN=$who" 2>/dev/null
    openssl x509 -req -in "$who/csr.pem" -CA identity_ca.pem -CAkey identity_ca.key -CAcreateserial -days "$days" \
      -out "$who/cert.pem" 2>/dev/null
    rm -f "$who/csr.pem"
  fi
  local subject
  subject=$(openssl x509 -in "$who/cert.pem" -noout -subject -nameopt RFC2253 | sed 's/^subject=//')
  cat >"$who/permissions.xml" <<EOF
<?xml version="1.0" encoding="UTF-8"?>
<dds xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance"
     xsi:noNamespaceSchemaLocation="http://www.omg.org/spec/DDS-SECURITY/20170901/omg_shared_ca_permissions.xsd">
  <permissions>
    <grant name="segway_$who">
      <subject_name>$subject</subject_name>
      <validity><not_before>$now</not_before><not_after>$until</not_after></validity>
$rules      <default>DENY</default>
    </grant>
  </permissions>
</dds>
EOF
  sign "$who/permissions.xml" "$who/permissions.p7s"
}
grant plant "state" "command safety"
grant controller "command" "state setpoint"
grant supervisor "safety" "state command"
grant observer "" "state command safety setpoint"
grant operator "setpoint" "safety"
chmod 644 ./*.pem ./*.p7s ./*.xml ./*/cert.pem ./*/permissions.*
echo "PKI for domain $domain in $(pwd): identity CA, permissions CA, governance, and plant, controller, supervisor, observer, operator"
