#include "services/dds/security.hpp"

#include <filesystem>
#include <fstream>
#include <stdexcept>

namespace isac::dds {

namespace {

// "file:///abs/path" of a file in `dir`.
std::string file_uri(const std::string& dir, const std::string& name) {
  return "file://" + std::filesystem::absolute(std::filesystem::path(dir) / name).lexically_normal().string();
}

}  // namespace

const std::vector<std::string>& security_files() {
  static const std::vector<std::string> kFiles = {"identity_ca.pem",    "cert.pem",       "key.pem",
                                                  "permissions_ca.pem", "governance.p7s", "permissions.p7s"};
  return kFiles;
}

void check_security_dir(const std::string& dir) {
  for (const std::string& name : security_files()) {
    const std::filesystem::path file = std::filesystem::path(dir) / name;
    if (!std::ifstream(file)) {
      throw std::runtime_error(file.string() +
                               " is missing or unreadable (scripts/make-dds-pki writes an identity folder)");
    }
  }
}

void apply_security(eprosima::fastdds::dds::DomainParticipantQos& qos, const std::string& dir) {
  try {
    check_security_dir(dir);
  } catch (const std::runtime_error& e) {
    throw std::runtime_error("DDS Security folder " + dir + ": " + e.what());
  }
  auto& p = qos.properties().properties();
  p.emplace_back("dds.sec.auth.plugin", "builtin.PKI-DH");
  p.emplace_back("dds.sec.auth.builtin.PKI-DH.identity_ca", file_uri(dir, "identity_ca.pem"));
  p.emplace_back("dds.sec.auth.builtin.PKI-DH.identity_certificate", file_uri(dir, "cert.pem"));
  p.emplace_back("dds.sec.auth.builtin.PKI-DH.private_key", file_uri(dir, "key.pem"));
  p.emplace_back("dds.sec.access.plugin", "builtin.Access-Permissions");
  p.emplace_back("dds.sec.access.builtin.Access-Permissions.permissions_ca", file_uri(dir, "permissions_ca.pem"));
  p.emplace_back("dds.sec.access.builtin.Access-Permissions.governance", file_uri(dir, "governance.p7s"));
  p.emplace_back("dds.sec.access.builtin.Access-Permissions.permissions", file_uri(dir, "permissions.p7s"));
  p.emplace_back("dds.sec.crypto.plugin", "builtin.AES-GCM-GMAC");
}

}  // namespace isac::dds
