#pragma once
/// @file
/// Where a participant is on the network, and its participant QoS made from the XML profile of
/// its transport family (deploy/qos/) with that applied: the host's address, the initial peers,
/// the discovery servers, DDS Security's PKI (checked here first, so that a bad certificate is
/// named by the project and not only by Fast DDS's "initialization error").

#include <stdexcept>
#include <string>
#include <vector>

#include <fastdds/dds/domain/qos/DomainParticipantQos.hpp>

namespace segway::dds {

namespace fdds = eprosima::fastdds::dds;

/// Where a participant is on the network, when the profile's own addresses are not it: one
/// profile template for several hosts, the addresses filled in from the config (dds.address,
/// dds.peers) or the command line when the service creates its participant.
struct Network {
  std::string address;             ///< this host's IPv4 address; empty: the profile's
  std::vector<std::string> peers;  ///< initial peers (IPv4); empty: the profile's
  /// Discovery servers "A:PORT[;B:PORT]" (ROS_DISCOVERY_SERVER's form): the participant is
  /// their CLIENT instead of discovering by initial peers. Empty: simple discovery.
  std::string discovery_server;
  /// DDS Security: the PKI folder (deploy/security/make-pki.sh) and the identity in it this
  /// participant uses (its sub-folder: cert.pem, key.pem, permissions.p7s). Empty: no security.
  std::string security_pki;
  std::string security_identity;
};

/// Fast DDS refused to create a secured participant (an identity or a permissions document it
/// does not accept: tampered, expired, signed by another CA): a configuration error (exit 2).
class SecurityRefused : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// The participant QoS of "<family>.participant" with `net` applied: with an address, every
/// UDPv4 transport of the profile is white-listed to it (and to loopback, for peers on the same
/// host) and the unicast locators (metatraffic
/// and user data) are on it; with peers, they replace the initial peers; with discovery
/// servers, the participant is their client (and the initial peers are not used); with a PKI,
/// the builtin DDS Security plugins (PKI-DH, Access-Permissions, AES-GCM-GMAC) on the
/// identity's files. Refuses a PKI with a family that uses data-sharing or shared memory.
/// @throws std::invalid_argument naming the profile, or the key when the family cannot take it
/// (an address for a family without a UDPv4 transport).
fdds::DomainParticipantQos participant_qos(const std::string& family, const Network& net = {});

/// Loads an XML profile file into the process (once per file).
/// @throws std::runtime_error naming the file when Fast DDS refuses it.
void load_profiles(const std::string& xml_file);

/// Loads the file and checks that the family's participant profile exists.
/// @throws std::invalid_argument naming the file or the missing profile.
void check_profiles(const std::string& xml_file, const std::string& family, const Network& net = {});

}  // namespace segway::dds
