// Where a submitted run came from (storage::RunInfo::source_commit): the git commit of the
// client's working directory, so that `cdkf show RUN` can say which tracker code and
// configuration files the run was made from.
#pragma once

#include <string>

namespace cdkf::client {

// $CDKF_SOURCE_COMMIT when set (a CI job whose checkout has no .git, a container), else the
// commit of the git checkout holding the working directory: "<40 hex>", with "+dirty" appended
// when tracked files have uncommitted changes; "" outside a git checkout or without git.
std::string SourceCommit();

}  // namespace cdkf::client
