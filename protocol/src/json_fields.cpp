#include "json_fields.h"

#include <utility>

namespace cdkf::protocol {

using nlohmann::json;

Status RequestError(std::string m) { return Status::InvalidArgument(std::move(m)); }
Status ReplyError(std::string m) { return Status::Corruption(std::move(m)); }

FieldReader::FieldReader(std::string_view body, std::string what, MakeError make_error)
    : what_(std::move(what)), make_error_(make_error) {
  if (body.empty()) return;  // no body: every field at its default
  if (Status bounds = dataset::CheckJsonBounds(body, what_ + ": the body"); !bounds.ok()) {
    status_ = make_error_(bounds.message());
    return;
  }
  owned_ = json::parse(body, nullptr, false);
  if (owned_.is_discarded()) {
    status_ = make_error_(what_ + ": the body is not valid JSON");
  } else if (!owned_.is_object()) {
    status_ = make_error_(what_ + ": the body is " + owned_.type_name() + ", not an object");
  }
}

FieldReader::FieldReader(const json* doc, std::string what, MakeError make_error)
    : what_(std::move(what)), make_error_(make_error), doc_(doc) {
  if (!doc->is_object()) status_ = make_error_(what_ + ": " + doc->type_name() + ", not an object");
}

void FieldReader::Fail(const std::string& field, const std::string& why) {
  if (status_.ok()) status_ = make_error_(what_ + ": " + field + ": " + why);
}

void FieldReader::Read(const char* key, std::string* out) {
  if (const json* v = Get(key)) {
    if (v->is_string()) {
      *out = v->get<std::string>();
    } else {
      Wrong(key, "a string", *v);
    }
  }
}

void FieldReader::Read(const char* key, double* out) {
  if (const json* v = Get(key)) {
    if (v->is_number()) {
      *out = v->get<double>();
    } else {
      Wrong(key, "a number", *v);
    }
  }
}

void FieldReader::Read(const char* key, int64_t* out) {
  if (const json* v = Get(key)) {
    if (v->is_number_integer()) {
      *out = v->get<int64_t>();
    } else {
      Wrong(key, "an integer", *v);
    }
  }
}

void FieldReader::Read(const char* key, int* out) {
  int64_t wide = *out;
  Read(key, &wide);
  if (wide < INT32_MIN || wide > INT32_MAX) {
    Fail(key, std::to_string(wide) + " is out of range");
    return;
  }
  *out = static_cast<int>(wide);
}

void FieldReader::Read(const char* key, bool* out) {
  if (const json* v = Get(key)) {
    if (v->is_boolean()) {
      *out = v->get<bool>();
    } else {
      Wrong(key, "true or false", *v);
    }
  }
}

void FieldReader::Read(const char* key, std::map<std::string, std::string>* out) {
  if (const json* v = Get(key)) {
    if (!v->is_object()) return Wrong(key, "an object of strings", *v);
    for (const auto& [k, value] : v->items()) {
      if (!value.is_string()) return Fail(std::string(key) + "." + k, "expected a string");
      (*out)[k] = value.get<std::string>();
    }
  }
}

void FieldReader::Read(const char* key, std::vector<std::string>* out) {
  if (const json* v = Get(key)) {
    if (!v->is_array()) return Wrong(key, "an array of strings", *v);
    for (const json& e : *v) {
      if (!e.is_string()) return Wrong(key, "an array of strings", *v);
      out->push_back(e.get<std::string>());
    }
  }
}

void FieldReader::Read(const char* key, std::optional<std::string>* out) {
  if (const json* v = Get(key)) {
    if (v->is_null()) return;
    if (!v->is_string()) return Wrong(key, "a string", *v);
    *out = v->get<std::string>();
  }
}

void FieldReader::Read(const char* key, std::vector<AgentSource>* out) {
  if (const json* v = Get(key)) {
    Result<std::vector<AgentSource>> agents = AgentsFromJson(*v, what_ + ": " + key);
    if (!agents.ok()) {
      status_ = make_error_(agents.status().message());
      return;
    }
    *out = std::move(*agents);
  }
}

void FieldReader::ReadDocument(const char* key, std::string* out) {
  if (const json* v = Get(key)) {
    if (v->is_string()) {
      *out = v->get<std::string>();
    } else if (v->is_object()) {
      *out = v->dump();
    } else if (!v->is_null()) {
      Wrong(key, "a JSON object or its text", *v);
    }
  }
}

const json* FieldReader::Get(const char* key) const {
  if (!status_.ok() || !doc_->is_object()) return nullptr;
  auto it = doc_->find(key);
  return it == doc_->end() ? nullptr : &*it;
}

void FieldReader::Wrong(const char* key, const char* expected, const json& got) {
  Fail(key, std::string("expected ") + expected + ", got " + got.type_name());
}

}  // namespace cdkf::protocol
