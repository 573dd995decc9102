#include "dds/network.h"

#include <mutex>
#include <set>
#include <stdexcept>

#include <arpa/inet.h>
#include <openssl/asn1.h>
#include <openssl/err.h>
#include <openssl/pem.h>
#include <openssl/pkcs7.h>
#include <openssl/x509.h>
#include <openssl/x509_vfy.h>

#include <ctime>

#include <filesystem>

#include <fastdds/dds/domain/DomainParticipantFactory.hpp>
#include <fastdds/rtps/attributes/ServerAttributes.h>
#include <fastdds/rtps/transport/UDPv4TransportDescriptor.h>
#include <fastrtps/utils/IPLocator.h>
#include <fastrtps/xmlparser/XMLProfileManager.h>

namespace segway::dds {

void load_profiles(const std::string& xml_file) {
  static std::mutex mutex;
  static std::set<std::string> loaded;
  const std::lock_guard<std::mutex> lock(mutex);
  if (loaded.count(xml_file)) return;
  if (fdds::DomainParticipantFactory::get_instance()->load_XML_profiles_file(xml_file) != ReturnCode_t::RETCODE_OK)
    throw std::runtime_error("Fast DDS refused the QoS profile file '" + xml_file + "' (missing or not valid XML)");
  loaded.insert(xml_file);
}

namespace {
eprosima::fastrtps::rtps::Locator_t udpv4_locator(const std::string& key, const std::string& address) {
  in_addr a{};
  if (inet_pton(AF_INET, address.c_str(), &a) != 1)
    throw std::invalid_argument(key + ": must be an IPv4 address a.b.c.d (got '" + address + "')");
  eprosima::fastrtps::rtps::Locator_t l;
  l.kind = LOCATOR_KIND_UDPv4;
  l.port = 0;  // Fast DDS fills the well-known ports (initial peers: those of participant ids 0..3)
  eprosima::fastrtps::rtps::IPLocator::setIPv4(l, address);
  return l;
}

std::string openssl_error() {
  const unsigned long e = ERR_get_error();
  char buf[256] = "unknown";
  if (e) ERR_error_string_n(e, buf, sizeof buf);
  ERR_clear_error();
  return buf;
}

/// A store with the certificates of a CA file. @throws std::invalid_argument.
std::unique_ptr<X509_STORE, void (*)(X509_STORE*)> ca_store(const std::string& file) {
  std::unique_ptr<X509_STORE, void (*)(X509_STORE*)> store(X509_STORE_new(), X509_STORE_free);
  if (!store || X509_STORE_load_locations(store.get(), file.c_str(), nullptr) != 1)
    throw std::invalid_argument("dds.security.pki: cannot read the CA '" + file + "': " + openssl_error());
  return store;
}

/// The text of an S/MIME document signed by a certificate of `store`. @throws std::invalid_argument.
std::string verified_text(X509_STORE* store, const std::string& file) {
  std::unique_ptr<BIO, int (*)(BIO*)> in(BIO_new_file(file.c_str(), "r"), BIO_free);
  if (!in) throw std::invalid_argument("dds.security.pki: cannot read '" + file + "'");
  BIO* content = nullptr;
  std::unique_ptr<PKCS7, void (*)(PKCS7*)> p7(SMIME_read_PKCS7(in.get(), &content), PKCS7_free);
  std::unique_ptr<BIO, int (*)(BIO*)> content_guard(content, BIO_free);
  if (!p7) throw std::invalid_argument("dds.security.pki: '" + file + "' is not an S/MIME signed document");
  std::unique_ptr<BIO, int (*)(BIO*)> out(BIO_new(BIO_s_mem()), BIO_free);
  if (PKCS7_verify(p7.get(), nullptr, store, content, out.get(), PKCS7_TEXT) != 1)
    throw std::invalid_argument("dds.security.pki: '" + file +
                                "' does not verify against the permissions CA (tampered, or signed by another CA): " +
                                openssl_error());
  BUF_MEM* mem = nullptr;
  BIO_get_mem_ptr(out.get(), &mem);
  return mem ? std::string(mem->data, mem->length) : std::string();
}

std::string between(const std::string& text, const std::string& open, const std::string& close) {
  const auto a = text.find(open);
  if (a == std::string::npos) return "";
  const auto b = text.find(close, a + open.size());
  return b == std::string::npos ? "" : text.substr(a + open.size(), b - a - open.size());
}

/// What Fast DDS checks when it creates a secured participant, checked first so that the
/// refusal names the file and the reason: the identity certificate chains to the identity
/// CA and is valid now; the governance and the permissions verify against the permissions
/// CA; the permissions' validity includes now.
void check_pki(const std::string& pki, const std::string& who) {
  const std::string id_ca = pki + "/identity_ca.pem", perm_ca = pki + "/permissions_ca.pem";
  const std::string cert_file = pki + "/" + who + "/cert.pem";
  {
    auto store = ca_store(id_ca);
    std::unique_ptr<BIO, int (*)(BIO*)> in(BIO_new_file(cert_file.c_str(), "r"), BIO_free);
    std::unique_ptr<X509, void (*)(X509*)> cert(in ? PEM_read_bio_X509(in.get(), nullptr, nullptr, nullptr) : nullptr,
                                               X509_free);
    if (!cert) throw std::invalid_argument("dds.security.pki: cannot read the certificate '" + cert_file + "'");
    std::unique_ptr<X509_STORE_CTX, void (*)(X509_STORE_CTX*)> ctx(X509_STORE_CTX_new(), X509_STORE_CTX_free);
    if (!ctx || X509_STORE_CTX_init(ctx.get(), store.get(), cert.get(), nullptr) != 1)
      throw std::runtime_error("dds.security.pki: OpenSSL could not set up the check of '" + cert_file + "'");
    if (X509_verify_cert(ctx.get()) != 1) {
      const int err = X509_STORE_CTX_get_error(ctx.get());
      const std::string head = "dds.security.pki: the identity certificate '" + cert_file + "' ";
      auto time_text = [](const ASN1_TIME* t) {
        std::unique_ptr<BIO, int (*)(BIO*)> b(BIO_new(BIO_s_mem()), BIO_free);
        char* text = nullptr;
        if (!b || ASN1_TIME_print(b.get(), t) != 1) return std::string("?");
        const long n = BIO_get_mem_data(b.get(), &text);
        return std::string(text, static_cast<std::size_t>(n));
      };
      switch (err) {
        case X509_V_ERR_CERT_HAS_EXPIRED:
          throw std::invalid_argument(head + "expired at " + time_text(X509_get0_notAfter(cert.get())));
        case X509_V_ERR_CERT_NOT_YET_VALID:
          throw std::invalid_argument(head + "is valid only from " + time_text(X509_get0_notBefore(cert.get())));
        case X509_V_ERR_UNABLE_TO_GET_ISSUER_CERT:
        case X509_V_ERR_UNABLE_TO_GET_ISSUER_CERT_LOCALLY:
        case X509_V_ERR_CERT_SIGNATURE_FAILURE:
        case X509_V_ERR_DEPTH_ZERO_SELF_SIGNED_CERT:
          throw std::invalid_argument(head + "is not signed by the identity CA '" + id_ca +
                                      "' (a certificate of another PKI?): " + X509_verify_cert_error_string(err));
        default:
          throw std::invalid_argument(head + "is not valid for the identity CA '" + id_ca +
                                      "': " + X509_verify_cert_error_string(err));
      }
    }
  }
  auto store = ca_store(perm_ca);
  (void)verified_text(store.get(), pki + "/governance.p7s");
  const std::string perm_file = pki + "/" + who + "/permissions.p7s";
  const std::string perms = verified_text(store.get(), perm_file);
  char now[32];
  const std::time_t t = std::time(nullptr);
  std::tm utc{};
  gmtime_r(&t, &utc);
  std::strftime(now, sizeof now, "%Y-%m-%dT%H:%M:%S", &utc);
  const std::string not_before = between(perms, "<not_before>", "</not_before>"),
                    not_after = between(perms, "<not_after>", "</not_after>");
  if (!not_after.empty() && not_after < now)
    throw std::invalid_argument("dds.security.pki: the permissions '" + perm_file + "' expired at " + not_after +
                                " (now " + now + " UTC)");
  if (!not_before.empty() && not_before > now)
    throw std::invalid_argument("dds.security.pki: the permissions '" + perm_file + "' are valid only from " +
                                not_before + " (now " + now + " UTC)");
}
}  // namespace

fdds::DomainParticipantQos participant_qos(const std::string& family, const Network& net) {
  namespace rtps = eprosima::fastdds::rtps;
  fdds::DomainParticipantQos pqos;
  const std::string profile = family + ".participant";
  if (fdds::DomainParticipantFactory::get_instance()->get_participant_qos_from_profile(profile, pqos) !=
      ReturnCode_t::RETCODE_OK)
    throw std::invalid_argument("dds.profile: no participant profile '" + profile + "' in the loaded QoS files");
  if (!net.address.empty()) {
    const auto here = udpv4_locator("dds.address", net.address);
    // The profile's descriptors are shared with the XML registry: replace, never modify.
    bool any_udp = false;
    for (auto& t : pqos.transport().user_transports) {
      if (const auto udp = std::dynamic_pointer_cast<rtps::UDPv4TransportDescriptor>(t)) {
        auto copy = std::make_shared<rtps::UDPv4TransportDescriptor>(*udp);
        // Loopback too: Fast DDS sends to a peer on the same host (e.g. the discovery server
        // beside the supervisor) by 127.0.0.1, so a participant must also listen there.
        copy->interfaceWhiteList = {net.address, "127.0.0.1"};
        t = copy;
        any_udp = true;
      }
    }
    if (!any_udp)
      throw std::invalid_argument("dds.address: profile '" + profile +
                                  "' has no UDPv4 user transport to put on it (use a UDP family, e.g. udp)");
    auto& builtin = pqos.wire_protocol().builtin;
    builtin.metatrafficUnicastLocatorList.clear();
    builtin.metatrafficUnicastLocatorList.push_back(here);
    pqos.wire_protocol().default_unicast_locator_list.clear();
    pqos.wire_protocol().default_unicast_locator_list.push_back(here);
  }
  if (!net.peers.empty()) {
    auto& peers = pqos.wire_protocol().builtin.initialPeersList;
    peers.clear();
    for (std::size_t i = 0; i < net.peers.size(); ++i)
      peers.push_back(udpv4_locator("dds.peers[" + std::to_string(i) + "]", net.peers[i]));
  }
  if (!net.security_pki.empty()) {
    namespace fsys = std::filesystem;
    const fsys::path pki(net.security_pki), me = pki / net.security_identity;
    const auto need = [](const fsys::path& f, const std::string& what) {
      if (!fsys::is_regular_file(f))
        throw std::invalid_argument("dds.security.pki: no " + what + " '" + f.string() +
                                    "' (deploy/security/make-pki.sh makes the folder)");
      return "file://" + fsys::absolute(f).lexically_normal().string();
    };
    if (!fsys::is_directory(pki))
      throw std::invalid_argument("dds.security.pki: no folder '" + pki.string() +
                                  "' (deploy/security/make-pki.sh DIR makes one)");
    if (net.security_identity.empty() || net.security_identity.find('/') != std::string::npos)
      throw std::invalid_argument("dds.security.identity: must name a folder of the PKI (got '" +
                                  net.security_identity + "')");
    if (!fsys::is_directory(me))
      throw std::invalid_argument("dds.security.identity: no identity '" + net.security_identity + "' in '" +
                                  pki.string() + "'");
    // Shared memory and data-sharing bypass the security plugins.
    for (const auto& t : pqos.transport().user_transports)
      if (!std::dynamic_pointer_cast<rtps::UDPv4TransportDescriptor>(t))
        throw std::invalid_argument("dds.security.pki: profile '" + profile +
                                    "' has a transport other than UDPv4 (shared memory is not protected): use udp");
    auto& props = pqos.properties().properties();
    const auto set = [&](const std::string& k, const std::string& v) { props.emplace_back(k, v); };
    set("dds.sec.auth.plugin", "builtin.PKI-DH");
    set("dds.sec.auth.builtin.PKI-DH.identity_ca", need(pki / "identity_ca.pem", "identity CA"));
    set("dds.sec.auth.builtin.PKI-DH.identity_certificate", need(me / "cert.pem", "identity certificate"));
    set("dds.sec.auth.builtin.PKI-DH.private_key", need(me / "key.pem", "private key"));
    set("dds.sec.access.plugin", "builtin.Access-Permissions");
    set("dds.sec.access.builtin.Access-Permissions.permissions_ca", need(pki / "permissions_ca.pem", "permissions CA"));
    set("dds.sec.access.builtin.Access-Permissions.governance", need(pki / "governance.p7s", "signed governance"));
    set("dds.sec.access.builtin.Access-Permissions.permissions", need(me / "permissions.p7s", "signed permissions"));
    set("dds.sec.crypto.plugin", "builtin.AES-GCM-GMAC");
  }
  if (!net.discovery_server.empty()) {
    auto& dc = pqos.wire_protocol().builtin.discovery_config;
    rtps::RemoteServerList_t servers;
    if (!rtps::load_environment_server_info(net.discovery_server, servers) || servers.empty())
      throw std::invalid_argument("dds.discovery_server: Fast DDS cannot read '" + net.discovery_server +
                                  "' as A:PORT[;B:PORT]");
    dc.discoveryProtocol = eprosima::fastrtps::rtps::DiscoveryProtocol_t::CLIENT;
    dc.m_DiscoveryServers = servers;
    pqos.wire_protocol().builtin.initialPeersList.clear();
  }
  return pqos;
}

void check_profiles(const std::string& xml_file, const std::string& family, const Network& net) {
  try {
    load_profiles(xml_file);
  } catch (const std::runtime_error& e) {
    throw std::invalid_argument(std::string("dds.qos_file: ") + e.what());
  }
  fdds::DomainParticipantQos pqos;
  if (fdds::DomainParticipantFactory::get_instance()->get_participant_qos_from_profile(family + ".participant", pqos) !=
      ReturnCode_t::RETCODE_OK)
    throw std::invalid_argument("dds.profile: no profile family '" + family + "' in '" + xml_file +
                                "' (its participant profile '" + family + ".participant' is missing)");
  (void)participant_qos(family, net);  // the addresses fit the family
  if (!net.security_pki.empty()) {
    check_pki(net.security_pki, net.security_identity);
    // Data-sharing bypasses the security plugins: every endpoint profile of a secured family
    // must have it OFF (the udp family has).
    for (const char* endpoint : {"state", "command", "safety"}) {
      eprosima::fastrtps::PublisherAttributes attr;
      const std::string name = family + "." + endpoint + ".writer";
      if (eprosima::fastrtps::xmlparser::XMLProfileManager::fillPublisherAttributes(name, attr, false) ==
              eprosima::fastrtps::xmlparser::XMLP_ret::XML_OK &&
          attr.qos.data_sharing.kind() != fdds::DataSharingKind::OFF)
        throw std::invalid_argument("dds.security.pki: profile '" + name +
                                    "' uses data-sharing, which DDS Security does not protect: use the udp family");
    }
  }
  // Writer and reader profiles are looked up when the entities are created; a missing one
  // fails there with its name.
}

}  // namespace segway::dds
