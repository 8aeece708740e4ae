// WorkspaceAccess: how a core .cpp reaches the buffers of the opaque workspace it implements.
//
// A workspace (HungarianWorkspace, DbscanWorkspace, ...) declares a private `struct Buffers`, held
// by a std::unique_ptr, and befriends WorkspaceAccess; only its own .cpp defines Buffers, so a
// change to the buffers recompiles that .cpp alone. The buffers are made on first use, which also
// makes a moved-from workspace usable again. Private to core/src.
#pragma once

#include <memory>

namespace cdkf {

struct WorkspaceAccess {
  // The buffers type of workspace W, for the helpers of W's .cpp.
  template <class W>
  using Buffers = typename W::Buffers;

  // The buffers of *ws, made on first use.
  template <class W>
  static Buffers<W>* Of(W* ws) {
    if (!ws->buffers_) ws->buffers_ = std::make_unique<Buffers<W>>();
    return ws->buffers_.get();
  }
};

}  // namespace cdkf
