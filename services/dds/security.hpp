// Security: DDS Security for every isac participant (Fast DDS's builtin plugins: PKI-DH
// authentication, Access-Permissions access control, AES-GCM-GMAC crypto). One folder per
// identity holds what a participant needs (scripts/make-dds-pki writes them):
// identity_ca.pem, permissions_ca.pem, governance.p7s, permissions.p7s, cert.pem, key.pem.
// A program turns it on with `--security DIR` (set_security_dir) or the environment variable
// ISAC_DDS_SECURITY=DIR; then participants that do not authenticate with the same CA, or whose
// signed permissions do not allow a topic, exchange nothing with it.
#pragma once

#include <string>
#include <vector>

#include <fastdds/dds/domain/qos/DomainParticipantQos.hpp>

namespace isac::dds {

// The files of an identity folder, in the order the plugins take them.
const std::vector<std::string>& security_files();

// Makes every participant this process creates from now on use the identity folder `dir`
// (empty: ISAC_DDS_SECURITY, or none). Throws std::runtime_error naming the first file of
// security_files() that is missing or unreadable.
void set_security_dir(const std::string& dir);

// The identity folder in use: set_security_dir's, else $ISAC_DDS_SECURITY, else "" (none).
std::string security_dir();

// Adds the security plugins' properties for identity folder `dir` to `qos`; throws
// std::runtime_error naming a missing file.
void apply_security(eprosima::fastdds::dds::DomainParticipantQos& qos, const std::string& dir);

}  // namespace isac::dds
