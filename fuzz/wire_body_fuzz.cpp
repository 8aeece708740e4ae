// Fuzz target: the JSON bodies of the wire (protocol/messages.h) on arbitrary bytes, as a
// hostile participant sends them to the server (requests) or a forged server to the client
// (replies). Properties: every request kind decodes to a value or an InvalidArgument, every
// reply kind to a value or a Corruption, never an exception or a crash, whatever the nesting
// (issue 29: a body nested 100,000 deep overflowed the server's stack); AddressTo and
// AddresseeOf take any body; a value decoded re-encodes to a body that decodes again.
#include <nlohmann/json.hpp>

#include "cdkf/dataset/bounded_json.h"
#include "cdkf/protocol/messages.h"
#include "cdkf/protocol/request_kinds.h"
#include "fuzz_support.h"

namespace {

using namespace cdkf;

template <typename T>
void Request(const std::string& body) {
  transport::Request wire;
  wire.kind = static_cast<int32_t>(protocol::RequestTraits<T>::kKind);
  wire.run_id = 3;
  wire.body = body;
  Result<T> r = protocol::DecodeRequest<T>(wire);
  if (!r.ok()) {
    CDKF_FUZZ_CHECK(r.status().code() == Status::Code::kInvalidArgument, r.status().ToString());
    return;
  }
  const transport::Request again = protocol::EncodeRequest(*r);
  CDKF_FUZZ_CHECK(protocol::DecodeRequest<T>(again).ok(), "re-encoded " + again.body);
}

template <typename T>
void Reply(const std::string& body) {
  transport::Reply wire;
  wire.body = body;
  Result<protocol::ReplyOf<T>> r = protocol::DecodeReply<protocol::ReplyOf<T>>(wire);
  if (!r.ok()) {
    CDKF_FUZZ_CHECK(r.status().code() == Status::Code::kCorruption, r.status().ToString());
  }
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string body(reinterpret_cast<const char*>(data), size);
  protocol::ForEachKind([&](auto kind) {  // every row of the table of request kinds
    using T = typename decltype(kind)::type;
    Request<T>(body);
    Reply<T>(body);
  });
  transport::Request addressed;
  addressed.body = body;
  (void)protocol::AddresseeOf(addressed);
  protocol::AddressTo("0123456789abcdef0123456789abcdef", &addressed);
  // A body within the bounds is still within them with the address added (one level at most).
  if (dataset::CheckJsonBounds(body, "body").ok()) {
    CDKF_FUZZ_CHECK(
        dataset::CheckJsonBounds(addressed.body, "addressed",
                                 {dataset::kMaxJsonBytes + 64, dataset::kMaxJsonDepth + 1})
            .ok(),
        addressed.body);
  }
  return 0;
}
