#include "bumpless/app/sha256.h"

#include <openssl/evp.h>

#include <array>
#include <cerrno>
#include <cstdio>
#include <cstring>
#include <memory>
#include <stdexcept>
#include <string>

#include <fmt/format.h>

#include "bumpless/io/runtime_library.h"

// OpenSSL's libcrypto is loaded at the first digest (bumpless/io/runtime_library.h): only
// `commission` and the report hash files, and linked, the library cost every command about 3 ms
// of CPU at start-up. Its SONAME and full path come from apps/CMakeLists.txt.
#ifndef BUMPLESS_CRYPTO_SONAME
#error "BUMPLESS_CRYPTO_SONAME (libcrypto's SONAME) is defined by apps/CMakeLists.txt"
#endif
#ifndef BUMPLESS_CRYPTO_FILE
#error "BUMPLESS_CRYPTO_FILE (libcrypto's full path) is defined by apps/CMakeLists.txt"
#endif

namespace bumpless::app {
namespace {

/// The EVP functions of OpenSSL the digest calls (types from openssl/evp.h).
struct Evp {
  decltype(&::EVP_MD_CTX_new) md_ctx_new = nullptr;
  decltype(&::EVP_MD_CTX_free) md_ctx_free = nullptr;
  decltype(&::EVP_sha256) sha256 = nullptr;
  decltype(&::EVP_DigestInit_ex) digest_init = nullptr;
  decltype(&::EVP_DigestUpdate) digest_update = nullptr;
  decltype(&::EVP_DigestFinal_ex) digest_final = nullptr;
  std::string error;  // empty: every function resolved
};

Evp LoadEvp() {
  Evp e;
  io::RuntimeLibrary library =
      io::RuntimeLibrary::Open({BUMPLESS_CRYPTO_SONAME, BUMPLESS_CRYPTO_FILE});
  if (!library.loaded()) {
    e.error = fmt::format(
        "SHA-256: the digest is OpenSSL's, and {} cannot be loaded ({}); install it (Debian: "
        "libssl3)",
        BUMPLESS_CRYPTO_SONAME, library.error());
    return e;
  }
  if (!(library.Resolve("EVP_MD_CTX_new", e.md_ctx_new) &&
        library.Resolve("EVP_MD_CTX_free", e.md_ctx_free) &&
        library.Resolve("EVP_sha256", e.sha256) &&
        library.Resolve("EVP_DigestInit_ex", e.digest_init) &&
        library.Resolve("EVP_DigestUpdate", e.digest_update) &&
        library.Resolve("EVP_DigestFinal_ex", e.digest_final))) {
    e.error = "SHA-256: " + library.error();
  }
  return e;
}

/// @throws std::runtime_error when libcrypto cannot be loaded.
const Evp& Crypto() {
  static const Evp evp = LoadEvp();  // once per process, thread-safe
  if (!evp.error.empty()) throw std::runtime_error(evp.error);
  return evp;
}

using DigestContext = std::unique_ptr<EVP_MD_CTX, decltype(&::EVP_MD_CTX_free)>;

DigestContext NewContext() {
  const Evp& evp = Crypto();
  DigestContext ctx(evp.md_ctx_new(), evp.md_ctx_free);
  if (!ctx || evp.digest_init(ctx.get(), evp.sha256(), nullptr) != 1) {
    throw std::runtime_error("SHA-256: OpenSSL could not initialise the digest");
  }
  return ctx;
}

void Update(EVP_MD_CTX* ctx, const void* data, std::size_t size) {
  if (Crypto().digest_update(ctx, data, size) != 1) {
    throw std::runtime_error("SHA-256: OpenSSL digest update failed");
  }
}

std::string Finish(EVP_MD_CTX* ctx) {
  std::array<unsigned char, EVP_MAX_MD_SIZE> digest{};
  unsigned int size = 0;
  if (Crypto().digest_final(ctx, digest.data(), &size) != 1) {
    throw std::runtime_error("SHA-256: OpenSSL digest final failed");
  }
  static constexpr char kHex[] = "0123456789abcdef";
  std::string hex;
  hex.reserve(2 * size);
  for (unsigned int i = 0; i < size; ++i) {
    hex.push_back(kHex[digest[i] >> 4]);
    hex.push_back(kHex[digest[i] & 0x0f]);
  }
  return hex;
}

}  // namespace

std::string Sha256Hex(std::string_view data) {
  DigestContext ctx = NewContext();
  Update(ctx.get(), data.data(), data.size());
  return Finish(ctx.get());
}

std::string Sha256OfFile(const std::filesystem::path& file) {
  std::unique_ptr<std::FILE, int (*)(std::FILE*)> f(std::fopen(file.c_str(), "rb"), &std::fclose);
  if (!f) {
    throw std::runtime_error(file.string() + ": cannot read: " + std::strerror(errno));
  }
  DigestContext ctx = NewContext();
  std::array<char, 65536> buffer{};
  while (true) {
    const std::size_t n = std::fread(buffer.data(), 1, buffer.size(), f.get());
    Update(ctx.get(), buffer.data(), n);
    if (n < buffer.size()) break;
  }
  if (std::ferror(f.get())) {
    throw std::runtime_error(file.string() + ": cannot read: " + std::strerror(errno));
  }
  return Finish(ctx.get());
}

}  // namespace bumpless::app
