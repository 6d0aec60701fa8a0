// SHA-256 against the FIPS 180-4 example vectors, for bytes and for a file read in blocks.
#include "services/digest/sha256.hpp"

#include <unistd.h>

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include <gtest/gtest.h>

namespace isac::digest {
namespace {

std::string digest_of(const std::string& text) {
  return sha256_hex(std::span<const uint8_t>(reinterpret_cast<const uint8_t*>(text.data()), text.size()));
}

TEST(Sha256Test, KnownVectors) {
  EXPECT_EQ(digest_of(""), "e3b0c44298fc1c149afbf4c8996fb92427ae41e4649b934ca495991b7852b855");
  EXPECT_EQ(digest_of("abc"), "ba7816bf8f01cfea414140de5dae2223b00361a396177a9cb410ff61f20015ad");
  EXPECT_EQ(digest_of("abcdbcdecdefdefgefghfghighijhijkijkljklmklmnlmnomnopnopq"),
            "248d6a61d20638b8e5c026930c3e6039a33ce45964ff2167f6ecedd419db06c1");
}

TEST(Sha256Test, FileOfSeveralBlocksEqualsItsBytes) {
  // A million 'a' (FIPS 180-4's long example): 16 blocks of the file reader.
  const std::string text(1000000, 'a');
  const auto path = std::filesystem::temp_directory_path() / ("isac_sha256_test_" + std::to_string(::getpid()));
  std::ofstream(path, std::ios::binary) << text;
  EXPECT_EQ(sha256_file_hex(path.string()), "cdc76e5c9914fb9281a1c7e284d73e67f1809a48a497200e046d39ccc7112cd0");
  EXPECT_EQ(sha256_file_hex(path.string()), digest_of(text));
  std::filesystem::remove(path);
}

TEST(Sha256Test, UnreadableFileIsNamed) {
  try {
    sha256_file_hex("/nonexistent/isac.pt");
    FAIL() << "no throw";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("/nonexistent/isac.pt"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace isac::digest
