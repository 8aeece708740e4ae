// Each message's body fields, listed once: VisitFields(message, visitor) names every field of a
// message's JSON body for the encoder (FieldWriter) and the decoder (FieldReader) alike
// (json_fields.h says what each call means). The order is the decoder's: the first bad field
// named is the first in this order. A message whose body has no fields has no VisitFields (its
// body is empty and never read); a field kept outside the body (a run id, a frame count) is in
// messages.cpp's envelope functions.
#pragma once

#include <concepts>
#include <string>
#include <type_traits>
#include <utility>

#include "cdkf/protocol/messages.h"
#include "cdkf/storage/run_store.h"

namespace cdkf::protocol {

// R is T or const T: a field list serves the encoder (const) and the decoder.
template <typename R, typename T>
concept Is = std::same_as<std::remove_const_t<R>, T>;

// ---- Requests ------------------------------------------------------------------------------

// The history metadata, the configuration and the request key only when there are some, so
// that a body without them is version 1's.
void VisitFields(Is<BeginRunRequest> auto& r, auto& v) {
  v("name", r.name);
  v("preset", r.preset);
  v.DocumentWhen(!r.config.empty(), "config", r.config);
  v("dataset", r.dataset);
  v("protocol", r.protocol);
  v("iou", r.iou);
  v.When(!r.tags.empty(), "tags", r.tags);
  v.When(!r.note.empty(), "note", r.note);
  v.When(!r.client_version.empty(), "client_version", r.client_version);
  v.When(!r.source_commit.empty(), "source_commit", r.source_commit);
  v.When(!r.request_key.empty(), "request_key", r.request_key);
  v.When(!r.agents.empty(), "agents", r.agents);
}

// The credential travels only when there is one, so that a body without it is version 1's.
void VisitCredential(auto& r, auto& v) {
  v.When(!r.credential.empty(), "credential", r.credential);
}

void VisitFields(Is<EndRunRequest> auto& r, auto& v) { VisitCredential(r, v); }

void VisitFields(Is<AbortRequest> auto& r, auto& v) {
  v("reason", r.reason);
  VisitCredential(r, v);
}

// The history filters, the sort and the page only in the listing form.
void VisitFields(Is<QueryRunsRequest> auto& r, auto& v) {
  v("name", r.name);
  v("preset", r.preset);
  v("status", r.status);
  v.When(r.listing, "listing", r.listing);
  v.When(r.listing, "since", r.since);
  v.When(r.listing, "dataset", r.dataset);
  v.When(r.listing, "tags", r.tags);
  v.When(r.listing, "where", r.where);
  v.When(r.listing, "sort", r.sort);
  v.When(r.listing, "limit", r.limit);
  v.When(r.listing, "offset", r.offset);
  v.When(r.listing && !r.columns.empty(), "columns", r.columns);
}

void VisitFields(Is<UpdateRunRequest> auto& r, auto& v) {
  v("set_tags", r.set_tags);
  v("remove_tags", r.remove_tags);
  v.When(r.note.has_value(), "note", r.note);
  VisitCredential(r, v);
}

void VisitFields(Is<DeleteRunRequest> auto& r, auto& v) { VisitCredential(r, v); }

void VisitFields(Is<TracksRequest> auto& r, auto& v) {
  v("sequence", r.sequence);
  v("frame", r.frame);
}

void VisitFields(Is<InputsRequest> auto& r, auto& v) {
  v("sequence", r.sequence);
  v("first", r.first);
  v("max_frames", r.max_frames);
}

void VisitFields(Is<ResumeRequest> auto& r, auto& v) { VisitCredential(r, v); }

// ---- Replies -------------------------------------------------------------------------------

void VisitFields(Is<BeginRunReply> auto& r, auto& v) { VisitCredential(r, v); }

void VisitFields(Is<ResumeReply> auto& r, auto& v) {
  v("next_batch", r.next_batch);
  v("frames", r.frames);
  v("sequence", r.sequence);
  v("frame", r.frame);
  v("replayed", r.replayed);
}

void VisitFields(Is<BatchAck> auto& r, auto& v) {
  v("batch", r.batch);
  v("duplicate", r.duplicate);
}

// ---- Stored rows in replies ----------------------------------------------------------------

// A run (QueryRuns, Summary, UpdateRun) but its agents; `status` is its status as text
// (storage::RunStatusName), which the caller turns into the RunStatus.
void VisitFields(Is<storage::RunRow> auto& r, auto& status, auto& v) {
  v("id", r.id);
  v("name", r.info.name);
  v("preset", r.info.preset);
  v("dataset", r.info.dataset);
  v("protocol", r.info.protocol);
  v("iou", r.info.iou);
  v("status", status);
  v("created", r.created);
  v("finished", r.finished);
  v("frames", r.frames);
  v("software_version", r.info.software_version);
  v("client_version", r.info.client_version);
  v("source_commit", r.info.source_commit);
  v("tags", r.info.tags);
  v("note", r.info.note);
}

// A track of a tracks reply (its sequence is the request's, not on the wire), its box's
// fields beside its own.
void VisitFields(Is<storage::TrackRow> auto& t, auto& v) {
  using Real = decltype(&t.box.x);  // double*, or const double* for the encoder
  v("frame", t.frame);
  v("id", t.track_id);
  for (const auto& [key, value] : {std::pair<const char*, Real>{"x", &t.box.x},
                                   {"y", &t.box.y},
                                   {"z", &t.box.z},
                                   {"l", &t.box.l},
                                   {"w", &t.box.w},
                                   {"h", &t.box.h},
                                   {"yaw", &t.box.yaw}}) {
    v(key, *value);
  }
  v("score", t.score);
  v("type", t.type);
}

}  // namespace cdkf::protocol
