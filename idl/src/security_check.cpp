#include "swarm/idl/security_check.h"

#include <openssl/bio.h>
#include <openssl/err.h>
#include <openssl/pem.h>
#include <openssl/pkcs7.h>
#include <openssl/x509.h>
#include <openssl/x509_vfy.h>
#include <unistd.h>

#include <filesystem>
#include <memory>
#include <optional>
#include <vector>

#include "swarm/idl/security_files.h"

namespace swarm::idl {
namespace {

template <typename T, void (*Free)(T*)>
struct Deleter {
  void operator()(T* p) const { Free(p); }
};
using Bio = std::unique_ptr<BIO, Deleter<BIO, BIO_free_all>>;
using Cert = std::unique_ptr<X509, Deleter<X509, X509_free>>;
using Key = std::unique_ptr<EVP_PKEY, Deleter<EVP_PKEY, EVP_PKEY_free>>;
using Store = std::unique_ptr<X509_STORE, Deleter<X509_STORE, X509_STORE_free>>;
using StoreCtx = std::unique_ptr<X509_STORE_CTX, Deleter<X509_STORE_CTX, X509_STORE_CTX_free>>;
using Pkcs7 = std::unique_ptr<PKCS7, Deleter<PKCS7, PKCS7_free>>;

std::string file_name(const std::string& path) {
  return std::filesystem::path(path).filename().string();
}

// OpenSSL's reasons for the last failure, first first ("digest failure; signature failure"),
// and clears its error queue.
std::string openssl_reason() {
  std::string reasons;
  for (unsigned long e; (e = ERR_get_error()) != 0;) {
    const char* reason = ERR_reason_error_string(e);
    if (reason && reasons.find(reason) == std::string::npos) {
      reasons += (reasons.empty() ? "" : "; ") + std::string(reason);
    }
  }
  return reasons.empty() ? "unknown reason" : reasons;
}

// "2026-12-23 19:46:44 UTC".
std::string format_time(const ASN1_TIME* t) {
  std::tm tm{};
  if (!t || ASN1_TIME_to_tm(t, &tm) != 1) return "?";
  char buf[32];
  std::strftime(buf, sizeof buf, "%Y-%m-%d %H:%M:%S UTC", &tm);
  return buf;
}

std::string iso_utc(std::time_t t) {
  std::tm tm{};
  gmtime_r(&t, &tm);
  char buf[32];
  std::strftime(buf, sizeof buf, "%Y-%m-%dT%H:%M:%S", &tm);
  return buf;
}

Cert read_certificate(const std::string& path) {
  Bio in(BIO_new_file(path.c_str(), "r"));
  return Cert(in ? PEM_read_bio_X509(in.get(), nullptr, nullptr, nullptr) : nullptr);
}

// Why `cert` (from `file`) is not valid at `now`; empty if it is.
std::string dates_problem(const std::string& file, X509* cert, std::time_t now) {
  std::time_t at = now;
  if (X509_cmp_time(X509_get0_notAfter(cert), &at) < 0) {
    return file + ": the certificate expired on " + format_time(X509_get0_notAfter(cert));
  }
  if (X509_cmp_time(X509_get0_notBefore(cert), &at) > 0) {
    return file + ": the certificate is not valid before " +
           format_time(X509_get0_notBefore(cert));
  }
  return {};
}

// The subject of `cert` as "CN=...,O=..." (RFC 2253, as permissions name it).
std::string subject(X509* cert) {
  Bio out(BIO_new(BIO_s_mem()));
  X509_NAME_print_ex(out.get(), X509_get_subject_name(cert), 0, XN_FLAG_RFC2253);
  char* data = nullptr;
  const long n = BIO_get_mem_data(out.get(), &data);
  return std::string(data, static_cast<std::size_t>(n));
}

// The text between <tag> and </tag> in `xml` from `from` (nullopt if there is none before
// `end`); `from` moves past it.
std::optional<std::string> element(const std::string& xml, const std::string& tag,
                                   std::size_t& from, std::size_t end = std::string::npos) {
  const std::string open = "<" + tag + ">", close = "</" + tag + ">";
  const std::size_t a = xml.find(open, from);
  if (a == std::string::npos || a >= end) return std::nullopt;
  const std::size_t b = xml.find(close, a + open.size());
  if (b == std::string::npos || b >= end) return std::nullopt;
  from = b + close.size();
  return xml.substr(a + open.size(), b - a - open.size());
}

std::string trim(const std::string& s) {
  const auto a = s.find_first_not_of(" \t\r\n");
  if (a == std::string::npos) return {};
  return s.substr(a, s.find_last_not_of(" \t\r\n") - a + 1);
}

// Why the grant of the permissions document `xml` (from `file`) for `subject_name` is not
// valid at `now`; empty if it is. With one grant, that one; with several, the one that names
// the subject as OpenSSL prints it (another spelling of the same name is left to Fast DDS).
std::string grant_problem(const std::string& file, const std::string& xml,
                          const std::string& subject_name, std::time_t now) {
  struct Grant {
    std::string name, subject, not_before, not_after;
  };
  std::vector<Grant> grants;
  for (std::size_t at = 0;;) {
    const std::size_t start = xml.find("<grant", at);
    if (start == std::string::npos) break;
    const std::size_t end = xml.find("</grant>", start);
    if (end == std::string::npos) break;
    Grant g;
    const std::size_t q = xml.find("name=\"", start);
    if (q != std::string::npos && q < end) {
      g.name = xml.substr(q + 6, xml.find('"', q + 6) - q - 6);
    }
    std::size_t from = start;
    g.subject = trim(element(xml, "subject_name", from, end).value_or(""));
    from = start;
    g.not_before = trim(element(xml, "not_before", from, end).value_or(""));
    from = start;
    g.not_after = trim(element(xml, "not_after", from, end).value_or(""));
    grants.push_back(g);
    at = end;
  }
  const Grant* grant = grants.size() == 1 ? &grants[0] : nullptr;
  for (const Grant& g : grants) {
    if (g.subject == subject_name) grant = &g;
  }
  if (!grant) return {};
  // xs:dateTime, compared as text in its fixed-width form (2026-12-24T19:46:44), taken as UTC.
  const auto stamp = [](const std::string& t) {
    return t.size() >= 19 && t[4] == '-' && t[10] == 'T' ? t.substr(0, 19) : std::string();
  };
  const std::string now_iso = iso_utc(now), before = stamp(grant->not_before),
                    after = stamp(grant->not_after);
  const std::string who = "the grant " + grant->name + " (" + grant->subject + ")";
  if (!after.empty() && after < now_iso) {
    return file + ": " + who + " expired on " + grant->not_after + " UTC (<not_after>)";
  }
  if (!before.empty() && before > now_iso) {
    return file + ": " + who + " is not valid before " + grant->not_before +
           " UTC (<not_before>)";
  }
  return {};
}

// Verifies the S/MIME document at `path` against `store` as Fast DDS does; its signed text,
// or nullopt with `why` set.
std::optional<std::string> signed_text(const std::string& path, X509_STORE* store,
                                       std::string& why) {
  Bio in(BIO_new_file(path.c_str(), "r"));
  BIO* content = nullptr;
  Pkcs7 p7(in ? SMIME_read_PKCS7(in.get(), &content) : nullptr);
  Bio indata(content);
  if (!p7) {
    why = "not an S/MIME signed document (" + openssl_reason() + ")";
    return std::nullopt;
  }
  Bio out(BIO_new(BIO_s_mem()));
  if (PKCS7_verify(p7.get(), nullptr, store, indata.get(), out.get(), PKCS7_TEXT) != 1) {
    const std::string reason = openssl_reason();
    why = reason.find("digest failure") != std::string::npos
              ? "altered after it was signed (the signature does not match its text: " +
                    reason + ")"
              : "its signature does not verify against the CA of ca.pem (" + reason + ")";
    return std::nullopt;
  }
  char* data = nullptr;
  const long n = BIO_get_mem_data(out.get(), &data);
  return std::string(data, static_cast<std::size_t>(n));
}

}  // namespace

std::string security_problems(const std::string& dir, const std::string& identity,
                              std::time_t now) {
  const SecurityFiles f = security_files(dir, identity);
  std::string problems;
  for (const std::string& path :
       {f.ca, f.certificate, f.private_key, f.governance, f.permissions}) {
    if (::access(path.c_str(), R_OK) != 0) problems += "cannot read " + path + "\n";
  }
  if (!problems.empty()) return problems;
  ERR_clear_error();
  const auto problem = [&](const std::string& path, const std::string& why) {
    problems += path + ": " + why + "\n";
  };

  const Cert ca = read_certificate(f.ca);
  if (!ca) {
    problem(f.ca, "not a PEM certificate (" + openssl_reason() + ")");
    return problems;
  }
  if (const std::string why = dates_problem(f.ca, ca.get(), now); !why.empty()) {
    problems += why + "\n";
  }
  Store store(X509_STORE_new());
  X509_STORE_add_cert(store.get(), ca.get());
  X509_VERIFY_PARAM_set_time(X509_STORE_get0_param(store.get()), now);

  const Cert cert = read_certificate(f.certificate);
  if (!cert) {
    problem(f.certificate, "not a PEM certificate (" + openssl_reason() + ")");
  } else {
    StoreCtx ctx(X509_STORE_CTX_new());
    X509_STORE_CTX_init(ctx.get(), store.get(), cert.get(), nullptr);
    if (X509_verify_cert(ctx.get()) != 1) {
      const int err = X509_STORE_CTX_get_error(ctx.get());
      const std::string reason = X509_verify_cert_error_string(err);
      if (X509_STORE_CTX_get_error_depth(ctx.get()) > 0) {
        // The CA itself (its dates are reported above).
        if (err != X509_V_ERR_CERT_HAS_EXPIRED && err != X509_V_ERR_CERT_NOT_YET_VALID) {
          problem(f.ca, reason);
        }
      } else if (err == X509_V_ERR_CERT_HAS_EXPIRED || err == X509_V_ERR_CERT_NOT_YET_VALID) {
        problems += dates_problem(f.certificate, cert.get(), now) + "\n";
      } else if (err == X509_V_ERR_UNABLE_TO_GET_ISSUER_CERT_LOCALLY ||
                 err == X509_V_ERR_UNABLE_TO_VERIFY_LEAF_SIGNATURE ||
                 err == X509_V_ERR_CERT_SIGNATURE_FAILURE) {
        problem(f.certificate, "not issued by the CA of " + file_name(f.ca) + " (" + reason +
                                   "): the certificate is of another CA");
      } else {
        problem(f.certificate, reason);
      }
    }
    ERR_clear_error();
    Bio key_in(BIO_new_file(f.private_key.c_str(), "r"));
    const Key key(key_in ? PEM_read_bio_PrivateKey(key_in.get(), nullptr, nullptr, nullptr)
                         : nullptr);
    if (!key) {
      problem(f.private_key, "not a PEM private key (" + openssl_reason() + ")");
    } else if (X509_check_private_key(cert.get(), key.get()) != 1) {
      ERR_clear_error();
      problem(f.private_key, "not the private key of " + file_name(f.certificate));
    }
  }

  std::string why;
  if (!signed_text(f.governance, store.get(), why)) problem(f.governance, why);
  const auto permissions = signed_text(f.permissions, store.get(), why);
  if (!permissions) {
    problem(f.permissions, why);
  } else if (cert) {
    if (const std::string w = grant_problem(f.permissions, *permissions, subject(cert.get()), now);
        !w.empty()) {
      problems += w + "\n";
    }
  }
  return problems;
}

}  // namespace swarm::idl
