// SHA-256 digests of input files, for the provenance of reports (OpenSSL's EVP interface).
#pragma once

#include <filesystem>
#include <string>
#include <string_view>

namespace bumpless::app {

/// Lower-case hex SHA-256 (64 characters) of `data`.
std::string Sha256Hex(std::string_view data);

/// Lower-case hex SHA-256 of the bytes of `file`.
/// @throws std::runtime_error "<file>: cannot read: <reason>".
std::string Sha256OfFile(const std::filesystem::path& file);

}  // namespace bumpless::app
