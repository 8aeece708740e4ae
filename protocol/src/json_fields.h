// The JSON side of the codecs (messages.cpp): FieldReader reads the fields of one JSON object
// body and FieldWriter writes them, both visitors of a message's one list of fields
// (message_fields.h). A field list calls, for each field in the order a decoder reads it:
//
//   v(key, member)                  always written; read when present
//   v.When(write, key, member)      written when `write`; read when present
//   v.DocumentWhen(write, key, s)   a JSON document kept as its text: written as a string when
//                                   `write`; read from a string or an object (its dump)
//
// Not thread-safe: one visitor per body.
#pragma once

#include <cstdint>
#include <map>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "cdkf/dataset/bounded_json.h"
#include "cdkf/protocol/messages.h"
#include "cdkf/status.h"

namespace cdkf::protocol {

// The errors of a bad body: InvalidArgument for a request (the client sent it), Corruption for
// a reply (the server did).
Status RequestError(std::string message);
Status ReplyError(std::string message);

// Reads the fields of one JSON object body, each with its default when absent. The first type
// error is kept (naming the message and the field) and every later read is a no-op, so a decoder
// reads all its fields and checks status() once. `make_error` is RequestError or ReplyError.
class FieldReader {
 public:
  using MakeError = Status (*)(std::string);
  FieldReader(std::string_view body, std::string what, MakeError make_error);
  // An element of a document already parsed.
  FieldReader(const nlohmann::json* doc, std::string what, MakeError make_error);

  const nlohmann::json& doc() const { return *doc_; }
  const Status& status() const { return status_; }
  void Fail(const std::string& field, const std::string& why);

  // The visitor of a field list.
  template <typename T>
  void operator()(const char* key, T& out) {
    Read(key, &out);
  }
  template <typename T>
  void When(bool, const char* key, T& out) {
    Read(key, &out);
  }
  void DocumentWhen(bool, const char* key, std::string& out) { ReadDocument(key, &out); }

  void Read(const char* key, std::string* out);
  void Read(const char* key, double* out);
  void Read(const char* key, int64_t* out);
  void Read(const char* key, int* out);
  void Read(const char* key, bool* out);
  void Read(const char* key, std::map<std::string, std::string>* out);  // an object of strings
  void Read(const char* key, std::vector<std::string>* out);            // an array of strings
  void Read(const char* key, std::optional<std::string>* out);          // a string, absent or null
  void Read(const char* key, std::vector<AgentSource>* out);            // AgentsFromJson
  // A JSON value kept as its text: a string as is, an object as its dump (null and absent: "").
  void ReadDocument(const char* key, std::string* out);

 private:
  const nlohmann::json* Get(const char* key) const;
  void Wrong(const char* key, const char* expected, const nlohmann::json& got);

  std::string what_;
  MakeError make_error_;
  nlohmann::json owned_;                 // a parsed body
  const nlohmann::json* doc_ = &owned_;  // what is read: owned_ or an element of another document
  Status status_;
};

// Writes the fields of one JSON object: null until a field is written.
class FieldWriter {
 public:
  template <typename T>
  void operator()(const char* key, const T& value) {
    body_[key] = value;
  }
  void operator()(const char* key, const std::optional<std::string>& value) {
    if (value) body_[key] = *value;
  }
  void operator()(const char* key, const std::vector<AgentSource>& agents) {
    body_[key] = AgentsToJson(agents);
  }
  template <typename T>
  void When(bool write, const char* key, const T& value) {
    if (write) (*this)(key, value);
  }
  void DocumentWhen(bool write, const char* key, const std::string& text) {
    When(write, key, text);
  }

  const nlohmann::json& body() const { return body_; }
  nlohmann::json& body() { return body_; }

 private:
  nlohmann::json body_;
};

// A JSON array of objects, each read by `read(element, what[i], &item)`; a reply's body, or an
// array inside one already parsed.
template <typename Item, typename ReadItem>
Status ReadJsonArray(const nlohmann::json& doc, const std::string& what, std::vector<Item>* out,
                     ReadItem read) {
  if (doc.is_discarded() || !doc.is_array()) return ReplyError(what + ": not a JSON array");
  out->reserve(doc.size());
  for (size_t i = 0; i < doc.size(); ++i) {
    Item item;
    CDKF_RETURN_IF_ERROR(read(doc[i], what + "[" + std::to_string(i) + "]", &item));
    out->push_back(std::move(item));
  }
  return Status::Ok();
}
template <typename Item, typename ReadItem>
Status ReadArray(std::string_view body, const std::string& what, std::vector<Item>* out,
                 ReadItem read) {
  return ReadJsonArray(dataset::ParseJsonOrDiscarded(body), what, out, read);
}

}  // namespace cdkf::protocol
