// SHA-256 of bytes and of files, as lowercase hex (what `sha256sum` prints): the identity of a
// weights file a run used (config.h: tracker.weights_sha256, error_model_sha256).
#pragma once

#include <cstdint>
#include <string>
#include <string_view>

#include "cdkf/status.h"

namespace cdkf::dataset {

// 64 lowercase hex digits.
std::string Sha256Hex(std::string_view bytes);

// The SHA-256 of the file's bytes. IoError naming the file when it cannot be read, or when it
// holds more than `max_bytes` (a device such as /dev/zero never ends).
Result<std::string> FileSha256(const std::string& path, int64_t max_bytes = int64_t{1} << 30);

}  // namespace cdkf::dataset
