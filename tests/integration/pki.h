#pragma once
/// @file
/// PKIs for the DDS Security cases, made by the shipped deploy/security/make-pki.sh, and the
/// certificates a PKI check must refuse: one of another identity CA, one that has expired.

#include <gtest/gtest.h>

#include <cstdlib>
#include <string>

#include "loop_fixture.h"

namespace segway::test {

/// A PKI for the loop's domain in the test's folder (DIR/<name>): its own identity and
/// permissions CAs, governance, and the plant, controller, supervisor and observer identities.
/// Two calls with different names are two PKIs that trust nothing of each other's.
inline std::string make_pki(const Loop& loop, const std::string& name = "pki") {
  const std::string dir = loop.path(name);
  const std::string cmd = std::string(SEGWAY_SOURCE_DIR "/deploy/security/make-pki.sh ") + dir + " --domain " +
                          std::to_string(loop.domain) + " >" + loop.path(name + ".log") + " 2>&1";
  EXPECT_EQ(std::system(cmd.c_str()), 0) << read_file(loop.path(name + ".log"));
  return dir;
}

/// Re-issues `who`'s identity certificate in `pki`, signed by the PKI's own identity CA with
/// the same key and subject, valid only from 2020-01-01 to 2020-01-02: expired, and otherwise
/// right. openssl ca is the only openssl 3.0 command that takes a start and an end date.
inline int expire_identity(const std::string& pki, const std::string& who) {
  const std::string cmd = "set -e; cd '" + pki + "'; d=$(mktemp -d); touch $d/index.txt; echo 1000 >$d/serial; "
                          "printf '[ca]\\ndefault_ca=c\\n[c]\\ndatabase=%s/index.txt\\nserial=%s/serial\\nnew_certs_dir=%s\\n"
                          "default_md=sha256\\npolicy=p\\npreserve=yes\\n[p]\\ncountryName=optional\\n"
                          "organizationName=optional\\ncommonName=supplied\\n' $d $d $d >$d/ca.cnf; "
                          "openssl req -new -key " + who + "/key.pem -subj '/C=XX/O=segway-rt/CN=" + who +
                          "' -out $d/csr.pem 2>/dev/null; "
                          "openssl ca -batch -config $d/ca.cnf -cert identity_ca.pem -keyfile identity_ca.key -in $d/csr.pem "
                          "-out " + who + "/cert.pem -startdate 20200101000000Z -enddate 20200102000000Z -notext "
                          ">$d/ca.log 2>&1 || { cat $d/ca.log >&2; exit 1; }; rm -rf $d";
  return std::system(cmd.c_str());
}

}  // namespace segway::test
