# isac_digest: SHA-256 of bytes and files (OpenSSL libcrypto, which Fast DDS's package brings).
find_package(OpenSSL REQUIRED)
add_library(isac_digest STATIC sha256.cpp)
target_link_libraries(isac_digest PRIVATE OpenSSL::Crypto)
isac_project_target(isac_digest)
