// The client's run credentials (the secret BeginRun returns to a run's owner; server/README.md,
// "Ownership"), kept so that a later process of the same user can resume or abort the run:
// `cdkf submit` saves it when the run begins and forgets it when the run completes;
// `cdkf submit --resume RUN` and `cdkf abort RUN` read it.
//
// Where: --credentials DIR, else $CDKF_CREDENTIALS, else $XDG_STATE_HOME/cdkf/credentials, else
// ~/.local/state/cdkf/credentials. One file per run, named <domain>-<partition>-<run>, mode 0600
// in a folder of mode 0700: another user of a shared host cannot read it.
#pragma once

#include <cstdint>
#include <string>

#include "cdkf/status.h"
#include "commands.h"

namespace cdkf::client {

// The folder of the credentials of the service `a` names.
std::string CredentialDir(const ConnectionArgs& a);
Status SaveCredential(const ConnectionArgs& a, int64_t run, const std::string& credential);
// "" when none is kept (a run begun elsewhere, or by a server before ownership).
std::string LoadCredential(const ConnectionArgs& a, int64_t run);
void ForgetCredential(const ConnectionArgs& a, int64_t run);

}  // namespace cdkf::client
