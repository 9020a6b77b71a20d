//! The `cspm sweep` client's HTTP/1.1, on std's sockets: one request a connection
//! (`Connection: close`), plain HTTP, no proxy, as the service speaks. An HTTP
//! client crate (reqwest with hyper-util, or ureq) was a tenth of a cold build
//! of `cspm` for these few lines (BENCHMARKS.md, "Cold build"; issue 34).

use std::io::{Read, Write};
use std::net::{TcpStream, ToSocketAddrs};
use std::time::Duration;

/// A server's address from a base URL: `http://HOST[:PORT][/PREFIX]`.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Origin {
    /// `HOST:PORT` as written (the `Host` header), the port 80 when none is given.
    authority: String,
    /// Where to connect: `authority` with its port.
    address: String,
    /// The path every request's path is appended to, without a trailing `/`.
    prefix: String,
}

impl Origin {
    /// Parses `http://HOST[:PORT][/PREFIX]`; `Err` says what is wrong with it.
    pub fn parse(base: &str) -> Result<Origin, String> {
        let Some(rest) = base.strip_prefix("http://") else {
            return Err(if base.starts_with("https://") {
                "expected an http:// URL (this client speaks plain HTTP, as `cspm serve` does)"
                    .into()
            } else {
                "expected an http:// URL".into()
            });
        };
        let (authority, prefix) = rest.split_once('/').unwrap_or((rest, ""));
        let usable = |b: u8| b.is_ascii_alphanumeric() || b".-_:[]%".contains(&b);
        if authority.is_empty() || !authority.bytes().all(usable) {
            return Err("expected a host (and a port) after http://".into());
        }
        // `[::1]` and `host` have no port; `[::1]:8080` and `host:8080` do.
        let has_port = authority
            .rsplit_once(':')
            .is_some_and(|(_, port)| !port.is_empty() && port.bytes().all(|b| b.is_ascii_digit()))
            && (!authority.starts_with('[') || authority.contains("]:"));
        let address = if has_port {
            authority.to_owned()
        } else {
            format!("{authority}:80")
        };
        let prefix = prefix.trim_end_matches('/');
        Ok(Origin {
            authority: authority.to_owned(),
            address,
            prefix: if prefix.is_empty() {
                String::new()
            } else {
                format!("/{prefix}")
            },
        })
    }

    /// Sends one request (`path` from the root of the API, starting with `/`) and
    /// reads its answer whole: the status and the body. Each connect, read and write
    /// waits at most `timeout`.
    pub fn request(
        &self,
        method: &str,
        path: &str,
        headers: &[(&str, &str)],
        body: Option<&[u8]>,
        timeout: Duration,
    ) -> std::io::Result<(u16, Vec<u8>)> {
        let mut head = format!(
            "{method} {}{path} HTTP/1.1\r\nhost: {}\r\nconnection: close\r\naccept: */*\r\n\
             user-agent: cspm/{}\r\n",
            self.prefix,
            self.authority,
            env!("CARGO_PKG_VERSION")
        );
        for (name, value) in headers {
            head.push_str(&format!("{name}: {value}\r\n"));
        }
        if let Some(body) = body {
            head.push_str(&format!("content-length: {}\r\n", body.len()));
        }
        head.push_str("\r\n");

        let mut stream = self.connect(timeout)?;
        stream.set_read_timeout(Some(timeout))?;
        stream.set_write_timeout(Some(timeout))?;
        stream.write_all(head.as_bytes())?;
        if let Some(body) = body {
            stream.write_all(body)?;
        }
        stream.flush()?;

        let mut received = Vec::new();
        let mut chunk = [0u8; 16 * 1024];
        loop {
            let n = match stream.read(&mut chunk) {
                Ok(n) => n,
                Err(e) if e.kind() == std::io::ErrorKind::Interrupted => continue,
                Err(e) => return Err(e),
            };
            received.extend_from_slice(&chunk[..n]);
            let eof = n == 0;
            match parse_response(&received, eof) {
                Ok(Some(answer)) => return Ok(answer),
                Ok(None) => {}
                Err(what) => {
                    return Err(std::io::Error::new(std::io::ErrorKind::InvalidData, what));
                }
            }
        }
    }

    /// A connection to the first of the host's addresses that answers.
    fn connect(&self, timeout: Duration) -> std::io::Result<TcpStream> {
        let mut last = None;
        for address in self.address.to_socket_addrs()? {
            match TcpStream::connect_timeout(&address, timeout) {
                Ok(stream) => return Ok(stream),
                Err(e) => last = Some(e),
            }
        }
        Err(last.unwrap_or_else(|| {
            std::io::Error::new(
                std::io::ErrorKind::NotFound,
                format!("{} has no address", self.authority),
            )
        }))
    }
}

/// The status and body of the response in `bytes` once it is all there (`None`:
/// read on), `eof` when the server has closed the connection. The body is framed by
/// `transfer-encoding: chunked`, else `content-length`, else the end of the stream.
fn parse_response(bytes: &[u8], eof: bool) -> Result<Option<(u16, Vec<u8>)>, String> {
    let incomplete = |what: &str| {
        if eof {
            Err(format!("the connection closed {what}"))
        } else {
            Ok(None)
        }
    };
    let Some(end) = find(bytes, b"\r\n\r\n") else {
        return incomplete("before the response's headers ended");
    };
    let head = std::str::from_utf8(&bytes[..end]).map_err(|_| "a response head not in ASCII")?;
    let mut lines = head.split("\r\n");
    let status_line = lines.next().unwrap_or_default();
    let status = match status_line.split(' ').collect::<Vec<_>>()[..] {
        [version, code, ..] if version.starts_with("HTTP/1.") => code.parse::<u16>().ok(),
        _ => None,
    }
    .ok_or_else(|| format!("not an HTTP/1.1 status line: {status_line:?}"))?;
    let mut chunked = false;
    let mut length = None;
    for line in lines {
        let Some((name, value)) = line.split_once(':') else {
            return Err(format!("not a header line: {line:?}"));
        };
        let value = value.trim();
        if name.eq_ignore_ascii_case("transfer-encoding") {
            chunked = value.to_ascii_lowercase().ends_with("chunked");
        } else if name.eq_ignore_ascii_case("content-length") {
            length = Some(
                value
                    .parse::<usize>()
                    .map_err(|_| format!("content-length {value:?}"))?,
            );
        }
    }
    let body = &bytes[end + 4..];
    if chunked {
        return match dechunk(body)? {
            Some(body) => Ok(Some((status, body))),
            None => incomplete("inside a chunked body"),
        };
    }
    match length {
        Some(n) if body.len() >= n => Ok(Some((status, body[..n].to_vec()))),
        Some(_) => incomplete("before the body's content-length"),
        None if eof => Ok(Some((status, body.to_vec()))),
        None => Ok(None),
    }
}

/// A chunked body decoded, once its last chunk (size 0) is in `bytes`.
fn dechunk(mut bytes: &[u8]) -> Result<Option<Vec<u8>>, String> {
    let mut body = Vec::new();
    loop {
        let Some(line_end) = find(bytes, b"\r\n") else {
            return Ok(None);
        };
        let line = std::str::from_utf8(&bytes[..line_end]).map_err(|_| "a chunk size")?;
        let size = line.split(';').next().unwrap_or_default().trim();
        let size = usize::from_str_radix(size, 16).map_err(|_| format!("chunk size {size:?}"))?;
        bytes = &bytes[line_end + 2..];
        if size == 0 {
            // Trailers (none from the service) end with an empty line.
            return Ok(find(bytes, b"\r\n").map(|_| body));
        }
        if bytes.len() < size + 2 {
            return Ok(None);
        }
        body.extend_from_slice(&bytes[..size]);
        bytes = &bytes[size + 2..];
    }
}

fn find(haystack: &[u8], needle: &[u8]) -> Option<usize> {
    haystack.windows(needle.len()).position(|w| w == needle)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn origins_are_host_port_and_prefix() {
        let o = Origin::parse("http://127.0.0.1:8080").unwrap();
        assert_eq!(
            (o.authority.as_str(), o.address.as_str(), o.prefix.as_str()),
            ("127.0.0.1:8080", "127.0.0.1:8080", "")
        );
        let o = Origin::parse("http://example.invalid/cspm/").unwrap();
        assert_eq!(
            (o.authority.as_str(), o.address.as_str(), o.prefix.as_str()),
            ("example.invalid", "example.invalid:80", "/cspm")
        );
        assert_eq!(Origin::parse("http://[::1]").unwrap().address, "[::1]:80");
        assert_eq!(
            Origin::parse("http://[::1]:9000/").unwrap().address,
            "[::1]:9000"
        );
        assert!(Origin::parse("https://example.invalid")
            .unwrap_err()
            .contains("plain HTTP"));
        assert!(Origin::parse("ftp://x").is_err());
        assert!(Origin::parse("http://").is_err());
        assert!(Origin::parse("http://a b:80").is_err());
    }

    #[test]
    fn a_response_is_whole_once_its_framing_says_so() {
        let sized = b"HTTP/1.1 201 Created\r\nContent-Length: 5\r\nx-y: z\r\n\r\nhello";
        assert_eq!(
            parse_response(sized, false),
            Ok(Some((201, b"hello".to_vec())))
        );
        assert_eq!(parse_response(&sized[..sized.len() - 1], false), Ok(None));
        assert!(parse_response(&sized[..sized.len() - 1], true).is_err());
        assert!(parse_response(b"HTTP/1.1 200 OK\r\n", true).is_err());

        let chunked =
            b"HTTP/1.1 200 OK\r\ntransfer-encoding: chunked\r\n\r\n4\r\nab,c\r\na;x=1\r\n0123456789\r\n0\r\n\r\n";
        assert_eq!(
            parse_response(chunked, false),
            Ok(Some((200, b"ab,c0123456789".to_vec())))
        );
        assert_eq!(
            parse_response(&chunked[..chunked.len() - 2], false),
            Ok(None)
        );
        assert!(parse_response(&chunked[..chunked.len() - 2], true).is_err());

        let unframed = b"HTTP/1.0 503 Service Unavailable\r\n\r\nbusy";
        assert_eq!(parse_response(unframed, false), Ok(None));
        assert_eq!(
            parse_response(unframed, true),
            Ok(Some((503, b"busy".to_vec())))
        );
        assert!(parse_response(b"SSH-2.0-x\r\n\r\n", false).is_err());
    }
}
