// Security: DDS Security for every isac participant (Fast DDS's builtin plugins: PKI-DH
// authentication, Access-Permissions access control, AES-GCM-GMAC crypto). One folder per
// identity holds what a participant needs (scripts/make-dds-pki writes them):
// identity_ca.pem, permissions_ca.pem, governance.p7s, permissions.p7s, cert.pem, key.pem.
// A program turns it on with `--security DIR` or the environment variable ISAC_DDS_SECURITY=DIR
// (its main puts the folder in DdsSettings::security_dir; the flag wins); then participants that
// do not authenticate with the same CA, or whose signed permissions do not allow a topic,
// exchange nothing with it.
#pragma once

#include <string>
#include <vector>

#include <fastdds/dds/domain/qos/DomainParticipantQos.hpp>

namespace isac::dds {

// The files of an identity folder, in the order the plugins take them.
const std::vector<std::string>& security_files();

// Throws std::runtime_error naming the first file of security_files() that is missing or
// unreadable in the identity folder `dir` (the caller names where `dir` came from).
void check_security_dir(const std::string& dir);

// Adds the security plugins' properties for identity folder `dir` to `qos`; throws
// std::runtime_error naming the folder and a missing file.
void apply_security(eprosima::fastdds::dds::DomainParticipantQos& qos, const std::string& dir);

}  // namespace isac::dds
