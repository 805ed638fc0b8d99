// A local RFC 3161 timestamp authority for the tests, made with OpenSSL's API: a test CA and a
// TSA certificate (extended key usage timeStamping, critical) generated at construction and
// written as PEM files, responses made with TS_RESP_CTX at a time the test chooses, and a tiny
// HTTP responder on 127.0.0.1 for --tsa-url. Nothing outside the machine is contacted.
#pragma once
#include <netinet/in.h>
#include <openssl/evp.h>
#include <openssl/pem.h>
#include <openssl/ts.h>
#include <openssl/x509.h>
#include <openssl/x509v3.h>
#include <sys/socket.h>
#include <unistd.h>

#include <atomic>
#include <ctime>
#include <stdexcept>
#include <string>
#include <thread>

namespace cagemark::test {

class LocalTsa {
 public:
  /// Generates the CA and the TSA certificate; writes `dir`/<name>-ca.pem and <name>-tsa.pem.
  LocalTsa(const std::string& dir, const std::string& name = "test") {
    ca_key_ = EVP_PKEY_Q_keygen(nullptr, nullptr, "EC", "P-256");
    tsa_key_ = EVP_PKEY_Q_keygen(nullptr, nullptr, "EC", "P-256");
    if (!ca_key_ || !tsa_key_) throw std::runtime_error("test TSA: key generation failed");
    ca_ = make_cert(name + " test CA", ca_key_, nullptr, ca_key_, true);
    tsa_ = make_cert(name + " test TSA", tsa_key_, ca_, ca_key_, false);
    ca_pem = dir + "/" + name + "-ca.pem";
    tsa_pem = dir + "/" + name + "-tsa.pem";
    write_pem(ca_pem, ca_);
    write_pem(tsa_pem, tsa_);
    time_ = std::time(nullptr);
  }
  ~LocalTsa() {
    stop_http();
    X509_free(ca_);
    X509_free(tsa_);
    EVP_PKEY_free(ca_key_);
    EVP_PKEY_free(tsa_key_);
  }
  LocalTsa(const LocalTsa&) = delete;
  LocalTsa& operator=(const LocalTsa&) = delete;

  std::string ca_pem, tsa_pem;  ///< trust anchors to give the verifier
  std::atomic<int> requests{0};

  /// genTime of the following responses (seconds since the epoch, UTC).
  void set_time(std::time_t t) { time_ = t; }

  /// A TimeStampResp (DER) for a TimeStampReq (DER).
  std::string respond(const std::string& request_der) {
    ++requests;
    TS_RESP_CTX* ctx = TS_RESP_CTX_new();
    TS_RESP_CTX_set_signer_cert(ctx, tsa_);
    TS_RESP_CTX_set_signer_key(ctx, tsa_key_);
    ASN1_OBJECT* policy = OBJ_txt2obj("1.3.6.1.4.1.99999.1", 1);
    TS_RESP_CTX_set_def_policy(ctx, policy);
    ASN1_OBJECT_free(policy);
    TS_RESP_CTX_add_md(ctx, EVP_sha256());
    TS_RESP_CTX_set_signer_digest(ctx, EVP_sha256());
    STACK_OF(X509)* chain = sk_X509_new_null();
    sk_X509_push(chain, ca_);
    TS_RESP_CTX_set_certs(ctx, chain);  // copies
    sk_X509_free(chain);
    TS_RESP_CTX_set_serial_cb(ctx, &LocalTsa::serial_cb, this);
    TS_RESP_CTX_set_time_cb(ctx, &LocalTsa::time_cb, this);
    BIO* in = BIO_new_mem_buf(request_der.data(), static_cast<int>(request_der.size()));
    TS_RESP* resp = TS_RESP_create_response(ctx, in);
    BIO_free(in);
    TS_RESP_CTX_free(ctx);
    if (!resp) throw std::runtime_error("test TSA: no response");
    unsigned char* buf = nullptr;
    const int n = i2d_TS_RESP(resp, &buf);
    TS_RESP_free(resp);
    std::string out(reinterpret_cast<char*>(buf), static_cast<std::size_t>(n));
    OPENSSL_free(buf);
    return out;
  }

  /// Serves POSTed requests on 127.0.0.1 (one connection at a time) until destroyed; returns the
  /// URL.
  std::string start_http() {
    listen_fd_ = ::socket(AF_INET, SOCK_STREAM, 0);
    sockaddr_in addr{};
    addr.sin_family = AF_INET;
    addr.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
    addr.sin_port = 0;
    if (::bind(listen_fd_, reinterpret_cast<sockaddr*>(&addr), sizeof addr) != 0 ||
        ::listen(listen_fd_, 8) != 0)
      throw std::runtime_error("test TSA: cannot listen on 127.0.0.1");
    socklen_t len = sizeof addr;
    ::getsockname(listen_fd_, reinterpret_cast<sockaddr*>(&addr), &len);
    running_ = true;
    server_ = std::thread([this] { serve(); });
    return "http://127.0.0.1:" + std::to_string(ntohs(addr.sin_port)) + "/tsa";
  }

 private:
  static ASN1_INTEGER* serial_cb(TS_RESP_CTX*, void* self) {
    ASN1_INTEGER* s = ASN1_INTEGER_new();
    ASN1_INTEGER_set(s, ++static_cast<LocalTsa*>(self)->serial_);
    return s;
  }
  static int time_cb(TS_RESP_CTX*, void* self, long* sec, long* usec) {
    *sec = static_cast<long>(static_cast<LocalTsa*>(self)->time_.load());
    *usec = 0;
    return 1;
  }

  static X509* make_cert(const std::string& cn, EVP_PKEY* key, X509* issuer, EVP_PKEY* issuer_key,
                         bool ca) {
    X509* x = X509_new();
    X509_set_version(x, 2);
    static long serial = 1;
    ASN1_INTEGER_set(X509_get_serialNumber(x), serial++);
    X509_gmtime_adj(X509_getm_notBefore(x), -86400L * 3650);
    X509_gmtime_adj(X509_getm_notAfter(x), 86400L * 3650);
    X509_set_pubkey(x, key);
    X509_NAME* name = X509_get_subject_name(x);
    X509_NAME_add_entry_by_txt(name, "CN", MBSTRING_ASC,
                               reinterpret_cast<const unsigned char*>(cn.c_str()), -1, -1, 0);
    X509_set_issuer_name(x, issuer ? X509_get_subject_name(issuer) : name);
    X509V3_CTX v3;
    X509V3_set_ctx(&v3, issuer ? issuer : x, x, nullptr, nullptr, 0);
    auto ext = [&](int nid, const char* value) {
      X509_EXTENSION* e = X509V3_EXT_conf_nid(nullptr, &v3, nid, value);
      X509_add_ext(x, e, -1);
      X509_EXTENSION_free(e);
    };
    if (ca) {
      ext(NID_basic_constraints, "critical,CA:TRUE");
      ext(NID_key_usage, "critical,keyCertSign,cRLSign");
    } else {
      ext(NID_basic_constraints, "critical,CA:FALSE");
      ext(NID_key_usage, "critical,digitalSignature");
      ext(NID_ext_key_usage, "critical,timeStamping");
    }
    X509_sign(x, issuer_key, EVP_sha256());
    return x;
  }
  static void write_pem(const std::string& path, X509* x) {
    BIO* b = BIO_new_file(path.c_str(), "w");
    PEM_write_bio_X509(b, x);
    BIO_free(b);
  }

  void serve() {
    while (running_) {
      const int fd = ::accept(listen_fd_, nullptr, nullptr);
      if (fd < 0) break;
      if (!running_) {
        ::close(fd);
        break;
      }
      std::string in;
      char buf[4096];
      std::size_t need = std::string::npos;
      while (true) {
        const ssize_t n = ::read(fd, buf, sizeof buf);
        if (n <= 0) break;
        in.append(buf, static_cast<std::size_t>(n));
        const auto head = in.find("\r\n\r\n");
        if (head != std::string::npos && need == std::string::npos) {
          std::size_t length = 0;
          auto cl = in.find("Content-Length:");
          if (cl == std::string::npos) cl = in.find("content-length:");
          if (cl != std::string::npos && cl < head) length = std::stoul(in.substr(cl + 15));
          need = head + 4 + length;
        }
        if (need != std::string::npos && in.size() >= need) break;
      }
      const auto head = in.find("\r\n\r\n");
      std::string body = head == std::string::npos ? "" : respond(in.substr(head + 4));
      const std::string reply =
          "HTTP/1.1 200 OK\r\nContent-Type: application/timestamp-reply\r\nContent-Length: " +
          std::to_string(body.size()) + "\r\nConnection: close\r\n\r\n" + body;
      std::size_t off = 0;
      while (off < reply.size()) {
        const ssize_t n = ::write(fd, reply.data() + off, reply.size() - off);
        if (n <= 0) break;
        off += static_cast<std::size_t>(n);
      }
      ::close(fd);
    }
  }
  void stop_http() {
    if (!server_.joinable()) return;
    running_ = false;
    // Wake accept() with a connection of our own.
    sockaddr_in addr{};
    socklen_t len = sizeof addr;
    ::getsockname(listen_fd_, reinterpret_cast<sockaddr*>(&addr), &len);
    const int fd = ::socket(AF_INET, SOCK_STREAM, 0);
    ::connect(fd, reinterpret_cast<sockaddr*>(&addr), sizeof addr);
    ::close(fd);
    server_.join();
    ::close(listen_fd_);
  }

  EVP_PKEY *ca_key_ = nullptr, *tsa_key_ = nullptr;
  X509 *ca_ = nullptr, *tsa_ = nullptr;
  std::atomic<std::time_t> time_{0};
  long serial_ = 0;
  int listen_fd_ = -1;
  std::atomic<bool> running_{false};
  std::thread server_;
};

}  // namespace cagemark::test
