// Run credentials: the secret BeginRun gives the run's owner, which a request from another client
// that changes the run (a resume, an end, an abort) must present. 128 random bits as 32 hex
// digits; the store keeps only its SHA-256, so a copy of the database does not hand out runs.
#pragma once

#include <string>
#include <string_view>

namespace cdkf::server {

// A new credential from the kernel's random source (std::random_device reads getrandom).
std::string NewCredential();
// SHA-256 of the credential, 64 lowercase hex digits.
std::string CredentialDigest(std::string_view credential);
// Whether `credential` hashes to `digest`, in time independent of where they differ.
bool CredentialMatches(std::string_view credential, std::string_view digest);

}  // namespace cdkf::server
