#include "cdkf/dataset/bounded_json.h"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstring>

namespace cdkf::dataset {

namespace {

std::string Named(const std::string& what, const std::string& path) {
  return what.empty() ? path : what + " " + path;
}

const char* KindOf(mode_t mode) {
  if (S_ISDIR(mode)) return "a directory";
  if (S_ISCHR(mode)) return "a character device";
  if (S_ISBLK(mode)) return "a block device";
  if (S_ISFIFO(mode)) return "a FIFO";
  if (S_ISSOCK(mode)) return "a socket";
  return "not a plain file";
}

template <typename Json>
Result<Json> Parse(std::string_view text, const std::string& where, JsonBounds bounds) {
  CDKF_RETURN_IF_ERROR(CheckJsonBounds(text, where, bounds));
  try {
    return Json::parse(text);
  } catch (const nlohmann::json::exception& e) {  // parse_error; out_of_range for 1e400
    return Status::InvalidArgument(where + ": not valid JSON: " + e.what());
  }
}

// Closes a file descriptor on every path out.
struct Fd {
  int fd = -1;
  ~Fd() {
    if (fd >= 0) ::close(fd);
  }
};

}  // namespace

Status CheckJsonBounds(std::string_view text, const std::string& where, JsonBounds bounds) {
  if (text.size() > bounds.max_bytes) {
    return Status::InvalidArgument(where + ": JSON of " + std::to_string(text.size()) +
                                   " bytes, the limit is " + std::to_string(bounds.max_bytes));
  }
  int depth = 0;
  bool in_string = false;
  for (size_t i = 0; i < text.size(); ++i) {
    const char c = text[i];
    if (in_string) {
      if (c == '\\') {
        ++i;  // the escaped character, whatever it is, cannot end the string
      } else if (c == '"') {
        in_string = false;
      }
      continue;
    }
    if (c == '"') {
      in_string = true;
    } else if (c == '[' || c == '{') {
      if (++depth > bounds.max_depth) {
        return Status::InvalidArgument(where + ": JSON nested deeper than " +
                                       std::to_string(bounds.max_depth) + " levels (at byte " +
                                       std::to_string(i) + ")");
      }
    } else if ((c == ']' || c == '}') && depth > 0) {
      --depth;  // an unbalanced close is the parser's to name
    }
  }
  return Status::Ok();
}

Result<nlohmann::json> ParseJson(std::string_view text, const std::string& where,
                                 JsonBounds bounds) {
  return Parse<nlohmann::json>(text, where, bounds);
}

Result<nlohmann::json> ParseFormatDocument(std::string_view text, const std::string& where,
                                           const std::string& format,
                                           const std::vector<std::string>& keys) {
  CDKF_ASSIGN_OR_RETURN(nlohmann::json doc, ParseJson(text, where));
  if (!doc.is_object()) return Status::InvalidArgument(where + ": must be a JSON object");
  auto f = doc.find("format");
  if (f == doc.end() || !f->is_string() || f->get<std::string>() != format)
    return Status::InvalidArgument(where + ": format: must be \"" + format + "\"");
  for (auto k = doc.begin(); k != doc.end(); ++k) {
    if (k.key() != "format" && std::find(keys.begin(), keys.end(), k.key()) == keys.end())
      return Status::InvalidArgument(where + ": " + k.key() + ": unknown key");
  }
  return doc;
}

Result<nlohmann::ordered_json> ParseOrderedJson(std::string_view text, const std::string& where,
                                                JsonBounds bounds) {
  return Parse<nlohmann::ordered_json>(text, where, bounds);
}

nlohmann::json ParseJsonOrDiscarded(std::string_view text, JsonBounds bounds) {
  if (!CheckJsonBounds(text, "", bounds).ok())
    return nlohmann::json(nlohmann::json::value_t::discarded);
  return nlohmann::json::parse(text, nullptr, false);
}

Result<std::string> ReadBoundedFile(const std::string& path, size_t max_bytes,
                                    const std::string& what) {
  const std::string name = Named(what, path);
  // O_NONBLOCK: opening a FIFO without a writer returns at once (and is then refused).
  Fd f{::open(path.c_str(), O_RDONLY | O_NONBLOCK | O_CLOEXEC)};
  if (f.fd < 0) {
    if (errno == ENOENT) return Status::NotFound(name + ": no such file");
    return Status::IoError(name + ": cannot open: " + std::strerror(errno));
  }
  struct stat st {};
  if (::fstat(f.fd, &st) != 0) return Status::IoError(name + ": " + std::strerror(errno));
  if (!S_ISREG(st.st_mode)) {
    return Status::InvalidArgument(name + ": is " + KindOf(st.st_mode) + ", not a regular file");
  }
  const auto too_big = [&](size_t n) {
    return Status::InvalidArgument(name + ": is " + std::to_string(n) + " bytes, the limit is " +
                                   std::to_string(max_bytes));
  };
  if (static_cast<uint64_t>(st.st_size) > max_bytes) return too_big(st.st_size);
  std::string text;
  text.reserve(static_cast<size_t>(st.st_size));
  char buf[1 << 16];
  while (true) {
    const ssize_t n = ::read(f.fd, buf, sizeof(buf));
    if (n < 0) {
      if (errno == EINTR) continue;
      return Status::IoError(name + ": read error: " + std::strerror(errno));
    }
    if (n == 0) break;
    if (text.size() + static_cast<size_t>(n) > max_bytes) return too_big(text.size() + n);
    text.append(buf, static_cast<size_t>(n));
  }
  return text;
}

}  // namespace cdkf::dataset
