// Digest: SHA-256 of bytes and of files, as lower-case hex (OpenSSL's libcrypto). The twin
// publishes a checkpoint's bytes with their SHA-256 on isac/policy; an agent checks them
// before it loads them, and the API lists checkpoints with theirs.
#pragma once

#include <cstdint>
#include <span>
#include <string>

namespace isac::digest {

// The SHA-256 of `bytes` as 64 lower-case hex digits.
std::string sha256_hex(std::span<const uint8_t> bytes);

// The SHA-256 of the file at `path`; throws std::runtime_error naming it when unreadable.
std::string sha256_file_hex(const std::string& path);

}  // namespace isac::digest
