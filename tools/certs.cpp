// tools/certs.cpp: `patchpanel certs` with OpenSSL's C API.
#include "certs.hpp"

#include <fcntl.h>
#include <fmt/format.h>
#include <openssl/err.h>
#include <openssl/evp.h>
#include <openssl/pem.h>
#include <openssl/pkcs7.h>
#include <openssl/rand.h>
#include <openssl/x509v3.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cstdio>
#include <cstring>
#include <ctime>
#include <filesystem>
#include <memory>

#include "csp/dds/host.hpp"
#include "csp/dds/openssl.hpp"
#include "nodes/juggler.hpp"
#include "juggle.hpp"

namespace tools {

namespace {

namespace fs = std::filesystem;

using csp::dds::openssl::Bio;
using csp::dds::openssl::Cert;
using csp::dds::openssl::Key;
using csp::dds::openssl::Pkcs7;

// A failure of OpenSSL itself (not of the input): the call and OpenSSL's words.
[[noreturn]] void failed(const char* call) {
  char buf[256] = "no reason given";
  if (const unsigned long e = ERR_get_error()) ERR_error_string_n(e, buf, sizeof buf);
  throw std::runtime_error(fmt::format("certs: {} failed: {}", call, buf));
}

struct Identity {
  Cert cert;
  Key key;
};

Key new_key(const std::string& kind) {
  Key k(kind == "rsa" ? EVP_RSA_gen(2048) : EVP_EC_gen("P-256"));
  if (!k) failed(kind == "rsa" ? "EVP_RSA_gen" : "EVP_EC_gen");
  return k;
}

void add_ext(X509* cert, X509* issuer, int nid, const char* value) {
  X509V3_CTX ctx;
  X509V3_set_ctx_nodb(&ctx);
  X509V3_set_ctx(&ctx, issuer, cert, nullptr, nullptr, 0);
  X509_EXTENSION* ext = X509V3_EXT_conf_nid(nullptr, &ctx, nid, value);
  if (!ext) failed("X509V3_EXT_conf_nid");
  X509_add_ext(cert, ext, -1);
  X509_EXTENSION_free(ext);
}

// A certificate for `cn` (O=patchpanel), valid from now for `days`, signed by `issuer`
// (itself when null: a CA).
Cert new_cert(const std::string& cn, EVP_PKEY* key, const Identity* issuer, int days, bool ca) {
  Cert c(X509_new());
  X509_set_version(c.get(), 2);  // v3
  unsigned char serial[8];
  if (RAND_bytes(serial, sizeof serial) != 1) failed("RAND_bytes");
  serial[0] &= 0x7f;  // positive
  BIGNUM* bn = BN_bin2bn(serial, sizeof serial, nullptr);
  BN_to_ASN1_INTEGER(bn, X509_get_serialNumber(c.get()));
  BN_free(bn);
  X509_gmtime_adj(X509_getm_notBefore(c.get()), 0);
  X509_gmtime_adj(X509_getm_notAfter(c.get()), static_cast<long>(days) * 86400);
  X509_set_pubkey(c.get(), key);
  X509_NAME* name = X509_get_subject_name(c.get());
  X509_NAME_add_entry_by_txt(name, "O", MBSTRING_UTF8, reinterpret_cast<const unsigned char*>("patchpanel"), -1, -1, 0);
  X509_NAME_add_entry_by_txt(name, "CN", MBSTRING_UTF8, reinterpret_cast<const unsigned char*>(cn.c_str()), -1, -1, 0);
  X509* signer = issuer ? issuer->cert.get() : c.get();
  X509_set_issuer_name(c.get(), X509_get_subject_name(signer));
  if (ca) {
    add_ext(c.get(), signer, NID_basic_constraints, "critical,CA:TRUE");
    // digitalSignature too: the permissions CA signs the S/MIME documents itself.
    add_ext(c.get(), signer, NID_key_usage, "critical,keyCertSign,cRLSign,digitalSignature");
  } else {
    add_ext(c.get(), signer, NID_basic_constraints, "critical,CA:FALSE");
    add_ext(c.get(), signer, NID_key_usage, "critical,digitalSignature,keyAgreement");
  }
  add_ext(c.get(), signer, NID_subject_key_identifier, "hash");
  if (X509_sign(c.get(), issuer ? issuer->key.get() : key, EVP_sha256()) <= 0) failed("X509_sign");
  return c;
}

// Writes `text` to `path` with `mode` (a key: 0600, also when the file was there).
void write_file(const fs::path& path, const std::string& text, mode_t mode) {
  const int fd = ::open(path.c_str(), O_WRONLY | O_CREAT | O_TRUNC, mode);
  if (fd < 0) throw UsageError(fmt::format("certs: cannot write {}: {}", path.string(), std::strerror(errno)));
  const bool ok = ::fchmod(fd, mode) == 0 && ::write(fd, text.data(), text.size()) == static_cast<ssize_t>(text.size());
  const int err = errno;
  if (::close(fd) != 0 || !ok) throw std::runtime_error(fmt::format("certs: writing {}: {}", path.string(), std::strerror(err)));
}

std::string bio_text(BIO* b) {
  char* p = nullptr;
  const long n = BIO_get_mem_data(b, &p);
  return std::string(p, static_cast<std::size_t>(n));
}
std::string pem(X509* c) {
  Bio b(BIO_new(BIO_s_mem()));
  if (PEM_write_bio_X509(b.get(), c) != 1) failed("PEM_write_bio_X509");
  return bio_text(b.get());
}
std::string pem(EVP_PKEY* k) {
  Bio b(BIO_new(BIO_s_mem()));
  if (PEM_write_bio_PrivateKey(b.get(), k, nullptr, nullptr, 0, nullptr, nullptr) != 1) failed("PEM_write_bio_PrivateKey");
  return bio_text(b.get());
}

// The document signed by the permissions CA as DDS Security wants it: S/MIME, the text
// in clear beside a detached PKCS#7 signature (`openssl smime -sign -text`).
std::string smime_signed(const std::string& text, const Identity& signer) {
  Bio in(BIO_new_mem_buf(text.data(), static_cast<int>(text.size())));
  const int flags = PKCS7_DETACHED | PKCS7_TEXT | PKCS7_STREAM;
  Pkcs7 p7(PKCS7_sign(signer.cert.get(), signer.key.get(), nullptr, in.get(), flags));
  if (!p7) failed("PKCS7_sign");
  Bio out(BIO_new(BIO_s_mem()));
  if (SMIME_write_PKCS7(out.get(), p7.get(), in.get(), flags) != 1) failed("SMIME_write_PKCS7");
  return bio_text(out.get());
}

// A CA kept in the directory (its certificate and key), or a new one written there.
Identity ca(const fs::path& dir, const std::string& stem, const std::string& cn, const CertsOptions& o, bool& made) {
  const fs::path cert_path = dir / (stem + ".pem");
  const fs::path key_path = dir / "ca" / (stem + "_key.pem");
  std::error_code ec;
  if (fs::exists(cert_path, ec) && fs::exists(key_path, ec)) {
    Identity id;
    Bio cb(BIO_new_file(cert_path.c_str(), "rb"));
    Bio kb(BIO_new_file(key_path.c_str(), "rb"));
    if (cb) id.cert.reset(PEM_read_bio_X509(cb.get(), nullptr, nullptr, nullptr));
    if (kb) id.key.reset(PEM_read_bio_PrivateKey(kb.get(), nullptr, nullptr, nullptr));
    if (!id.cert || !id.key || X509_check_private_key(id.cert.get(), id.key.get()) != 1) {
      ERR_clear_error();
      throw UsageError(fmt::format("certs: {} and {} are not a certificate and its key; remove both to make a new CA",
                                   cert_path.string(), key_path.string()));
    }
    return id;
  }
  made = true;
  Identity id;
  id.key = new_key(o.key);
  id.cert = new_cert(cn, id.key.get(), nullptr, o.days * 10, true);
  write_file(key_path, pem(id.key.get()), 0600);
  write_file(cert_path, pem(id.cert.get()), 0644);
  return id;
}

std::string xml_escaped(const std::string& s) {
  std::string o;
  for (char c : s) {
    switch (c) {
      case '&': o += "&amp;"; break;
      case '<': o += "&lt;"; break;
      case '>': o += "&gt;"; break;
      case '"': o += "&quot;"; break;
      default: o += c;
    }
  }
  return o;
}

std::string governance(int domain) {
  return fmt::format(R"(<?xml version="1.0" encoding="utf-8"?>
<!-- patchpanel certs: the domain's protection. Every participant authenticated; discovery,
     liveliness and every topic's submessages encrypted and authenticated (AES-GCM). A
     submessage holds its payload, so the samples are encrypted with it: data protection
     on top would encrypt each payload twice (docs/security.md). -->
<dds xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance"
     xsi:noNamespaceSchemaLocation="http://www.omg.org/spec/DDS-SECURITY/20170901/omg_shared_ca_governance.xsd">
  <domain_access_rules>
    <domain_rule>
      <domains><id>{}</id></domains>
      <allow_unauthenticated_participants>false</allow_unauthenticated_participants>
      <enable_join_access_control>true</enable_join_access_control>
      <discovery_protection_kind>ENCRYPT</discovery_protection_kind>
      <liveliness_protection_kind>ENCRYPT</liveliness_protection_kind>
      <rtps_protection_kind>NONE</rtps_protection_kind>
      <topic_access_rules>
        <topic_rule>
          <topic_expression>*</topic_expression>
          <enable_discovery_protection>true</enable_discovery_protection>
          <enable_liveliness_protection>true</enable_liveliness_protection>
          <enable_read_access_control>true</enable_read_access_control>
          <enable_write_access_control>true</enable_write_access_control>
          <metadata_protection_kind>ENCRYPT</metadata_protection_kind>
          <data_protection_kind>NONE</data_protection_kind>
        </topic_rule>
      </topic_access_rules>
    </domain_rule>
  </domain_access_rules>
</dds>
)",
                     domain);
}

std::string iso_time(const ASN1_TIME* t) {
  std::tm tm{};
  ASN1_TIME_to_tm(t, &tm);
  char buf[32];
  std::strftime(buf, sizeof buf, "%Y-%m-%dT%H:%M:%S", &tm);
  return buf;
}

// Host `self`'s grant: its streams to every other host to publish, theirs to it to
// subscribe to, in the network's partition, for as long as its certificate is valid.
std::string permissions(const topology::Topology& t, std::size_t self, X509* cert) {
  const std::string& me = t.hosts[self].name;
  std::string publish, subscribe;
  for (std::size_t p = 0; p < t.hosts.size(); ++p) {
    if (p == self) continue;
    publish += fmt::format("\n            <topic>{}</topic>", csp::dds::topic_name(me, t.hosts[p].name));
    subscribe += fmt::format("\n            <topic>{}</topic>", csp::dds::topic_name(t.hosts[p].name, me));
  }
  const std::string partition = xml_escaped(dds_partition(t));
  return fmt::format(R"(<?xml version="1.0" encoding="utf-8"?>
<!-- patchpanel certs: what host '{0}' may do, derived from {1}. -->
<dds xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance"
     xsi:noNamespaceSchemaLocation="http://www.omg.org/spec/DDS-SECURITY/20170901/omg_shared_ca_permissions.xsd">
  <permissions>
    <grant name="{0}">
      <subject_name>CN={0},O=patchpanel</subject_name>
      <validity>
        <not_before>{2}</not_before>
        <not_after>{3}</not_after>
      </validity>
      <allow_rule>
        <domains><id>{4}</id></domains>
        <publish>
          <topics>{5}
          </topics>
          <partitions><partition>{6}</partition></partitions>
        </publish>
        <subscribe>
          <topics>{7}
          </topics>
          <partitions><partition>{6}</partition></partitions>
        </subscribe>
      </allow_rule>
      <default>DENY</default>
    </grant>
  </permissions>
</dds>
)",
                     me, xml_escaped(fs::path(t.file).filename().string()), iso_time(X509_get0_notBefore(cert)),
                     iso_time(X509_get0_notAfter(cert)), t.domain, publish, partition, subscribe);
}

}  // namespace

int certs(const CertsOptions& o) {
  if (o.key != "ec" && o.key != "rsa") throw UsageError(fmt::format("certs: --key '{}' is not known; valid: ec, rsa", topology::shown(o.key)));
  topology::Registry registry;
  nodes::register_juggler(registry);
  const topology::Topology t = topology::load(o.topology, registry);
  if (t.hosts.empty()) {
    throw UsageError(fmt::format("certs: {} declares no hosts ([[host]]): there is no network to secure",
                                 topology::shown(o.topology)));
  }
  const fs::path dir = o.out;
  std::error_code ec;
  for (const fs::path& d : {dir, dir / "ca", dir / "hosts"}) {
    fs::create_directories(d, ec);
    if (ec) throw UsageError(fmt::format("certs: cannot make the directory {}: {}", d.string(), ec.message()));
  }
  fs::permissions(dir / "ca", fs::perms::owner_all, ec);  // the CAs' keys: nobody else's
  bool made_identity = false, made_permissions = false;
  const Identity identity_ca = ca(dir, "identity_ca", "patchpanel identity CA", o, made_identity);
  const Identity permissions_ca = ca(dir, "permissions_ca", "patchpanel permissions CA", o, made_permissions);
  const std::string gov = governance(t.domain);
  write_file(dir / "governance.xml", gov, 0644);
  write_file(dir / "governance.p7s", smime_signed(gov, permissions_ca), 0644);
  for (std::size_t i = 0; i < t.hosts.size(); ++i) {
    const std::string& name = t.hosts[i].name;
    const fs::path h = dir / "hosts" / name;
    fs::create_directories(h, ec);
    if (ec) throw UsageError(fmt::format("certs: cannot make the directory {}: {}", h.string(), ec.message()));
    Identity id;
    id.key = new_key(o.key);
    id.cert = new_cert(name, id.key.get(), &identity_ca, o.days, false);
    write_file(h / "identity_key.pem", pem(id.key.get()), 0600);
    write_file(h / "identity.pem", pem(id.cert.get()), 0644);
    const std::string perm = permissions(t, i, id.cert.get());
    write_file(h / "permissions.xml", perm, 0644);
    write_file(h / "permissions.p7s", smime_signed(perm, permissions_ca), 0644);
  }
  std::string names;
  for (const auto& h : t.hosts) names += (names.empty() ? "" : ", ") + h.name;
  fmt::print("{}: {} for {} hosts ({}), valid {} days, {} keys\n", dir.string(),
             made_identity || made_permissions ? "new CAs, credentials" : "the CAs kept, credentials anew", t.hosts.size(),
             names, o.days, o.key == "rsa" ? "RSA 2048" : "EC P-256");
  fmt::print("copy to each host: identity_ca.pem, permissions_ca.pem, governance.p7s and its own hosts/HOST/; never ca/\n");
  return 0;
}

}  // namespace tools
