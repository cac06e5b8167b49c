// Internal: how values are written into the database — timestamps as sortable
// ISO-8601 text, content hashes, sample blobs and channel lists.
#pragma once

#include "core/sample_table.hpp"

#include <chrono>
#include <string>
#include <string_view>
#include <vector>

namespace swinglab::storage::codec {

// format_timestamp (store.hpp) of the current time.
std::string now_text();
// now + lease, as a timestamp.
std::string lease_end(std::chrono::seconds lease);
// "YYYY-MM-DDTHH:MM:SSZ" or with ".mmm" before the Z: the forms that sort as text.
bool is_timestamp(std::string_view text);

// SHA-256 of the bytes, lower-case hex. Throws std::runtime_error only if
// OpenSSL itself fails (an infrastructure error).
std::string sha256_hex(std::string_view bytes);

// Sample blobs are little-endian IEEE-754 doubles whatever the host.
std::string encode_doubles(const std::vector<double>& values);
// The doubles of a blob; a partial trailing double is ignored.
std::vector<double> decode_doubles(std::string_view blob);

// "mx,my,..." in the given order; split_channels skips unknown names.
std::string join_channels(const std::vector<Channel>& channels);
std::vector<Channel> split_channels(std::string_view text);

}  // namespace swinglab::storage::codec
