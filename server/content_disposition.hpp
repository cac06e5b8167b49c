// Content-Disposition for downloads (RFC 6266): an ASCII fallback name for old
// clients and the exact name, percent-encoded UTF-8, in filename* (RFC 8187).
#pragma once

#include <string>
#include <string_view>

namespace swinglab::server {

// "attachment; filename=\"<fallback>\"; filename*=UTF-8''<encoded>". The
// fallback keeps printable ASCII except '"', '\\' and '%' and writes '_' for
// each of those, each control byte and each non-ASCII character (one '_' per
// UTF-8 sequence); the encoded name percent-encodes every byte outside RFC
// 8187's attr-char. Never fails: any bytes give a valid header value.
std::string attachment_disposition(std::string_view file_name);

}  // namespace swinglab::server
