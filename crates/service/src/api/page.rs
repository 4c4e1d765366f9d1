//! Cursor pagination of the lists (`?limit=&after=`).
//!
//! Every list answers, in its usual order, the items after the cursor
//! `after` — the key of the last item a client has (a scan's, change's or
//! audit entry's `seq`, a version's `version`, a facility's `id`, a model's
//! `name`, a plan's `id`) — and at most `limit` of them. When more follow,
//! the answer carries `Link: <…?limit=N&after=KEY>; rel="next"` (RFC 8288),
//! the same request for the next page. The body stays the plain array it was
//! before pagination: without `limit` a list answers every item, as it always
//! did. A `limit` of 0 or above [`MAX_LIMIT`], or an `after` that is no key of
//! the list's kind, is a 400.

use std::fmt::Display;
use std::str::FromStr;

use axum::extract::OriginalUri;
use axum::http::{header, HeaderMap, HeaderValue};
use serde::Deserialize;

use super::error::{ApiError, ApiResult};

/// The largest page.
pub const MAX_LIMIT: usize = 1000;

/// `?limit=&after=` of a list without other arguments. Other arguments are
/// ignored, as they were before these lists took any (a cache-buster stays harmless).
#[derive(Debug, Default, Deserialize)]
pub struct PageArgs {
    /// At most this many items (1 to [`MAX_LIMIT`]); default every item.
    pub limit: Option<usize>,
    /// The key of the last item of the previous page.
    pub after: Option<String>,
}

/// A page of a list: its items and the key to continue after, if more follow.
pub struct Page<T> {
    pub items: Vec<T>,
    pub next: Option<String>,
}

/// The page of `items` (in the list's order) that `limit` and `after` ask for;
/// `key` is an item's cursor, `what` names the key in messages (`"scan seq"`).
pub fn page<T, K>(
    items: Vec<T>,
    limit: Option<usize>,
    after: Option<&str>,
    key: impl Fn(&T) -> K,
    what: &str,
) -> ApiResult<Page<T>>
where
    K: Ord + FromStr + Display,
{
    if let Some(n) = limit {
        if n == 0 || n > MAX_LIMIT {
            return Err(ApiError::bad_request(format!(
                "limit={n}: a page holds 1 to {MAX_LIMIT} items"
            )));
        }
    }
    let after = match after {
        None | Some("") => None,
        Some(text) => Some(
            text.parse::<K>()
                .map_err(|_| ApiError::bad_request(format!("after={text:?} is not a {what}")))?,
        ),
    };
    let mut rest: Vec<T> = match &after {
        None => items,
        Some(cursor) => match items.iter().position(|i| key(i) == *cursor) {
            // The cursor's own item: everything after it, in the list's order.
            Some(at) => items.into_iter().skip(at + 1).collect(),
            // Gone since (a removed plan): every item with a later key.
            None => items.into_iter().filter(|i| key(i) > *cursor).collect(),
        },
    };
    let next = match limit {
        Some(n) if rest.len() > n => {
            rest.truncate(n);
            rest.last().map(|i| key(i).to_string())
        }
        _ => None,
    };
    Ok(Page { items: rest, next })
}

/// The `Link: <…>; rel="next"` header of `page`, continuing `uri` (the
/// request's own path and arguments, `limit` kept and `after` replaced).
pub fn link<T>(uri: &OriginalUri, page: &Page<T>) -> HeaderMap {
    let mut headers = HeaderMap::new();
    let Some(next) = &page.next else {
        return headers;
    };
    let mut query: Vec<String> = uri
        .query()
        .unwrap_or("")
        .split('&')
        .filter(|kv| !kv.is_empty() && !kv.starts_with("after="))
        .map(str::to_string)
        .collect();
    query.push(format!("after={}", encode(next)));
    let value = format!("<{}?{}>; rel=\"next\"", uri.path(), query.join("&"));
    if let Ok(v) = HeaderValue::from_str(&value) {
        headers.insert(header::LINK, v);
    }
    headers
}

/// `text` as a query value (unreserved characters kept, the rest %-escaped).
pub(crate) fn encode(text: &str) -> String {
    text.bytes()
        .map(|b| match b {
            b'A'..=b'Z' | b'a'..=b'z' | b'0'..=b'9' | b'-' | b'_' | b'.' | b'~' => {
                (b as char).to_string()
            }
            _ => format!("%{b:02X}"),
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn keys(p: &Page<i64>) -> Vec<i64> {
        p.items.clone()
    }

    #[test]
    fn pages_follow_the_cursor_and_end_without_a_next() {
        let all: Vec<i64> = (1..=5).collect();
        let first = page(all.clone(), Some(2), None, |i| *i, "seq").unwrap();
        assert_eq!(
            (keys(&first), first.next.as_deref()),
            (vec![1, 2], Some("2"))
        );
        let second = page(all.clone(), Some(2), Some("2"), |i| *i, "seq").unwrap();
        assert_eq!(keys(&second), vec![3, 4]);
        let last = page(all.clone(), Some(2), Some("4"), |i| *i, "seq").unwrap();
        assert_eq!((keys(&last), last.next), (vec![5], None));
        // A cursor whose item is gone continues at the next key.
        let gap = page(vec![1, 3, 5], Some(5), Some("2"), |i| *i, "seq").unwrap();
        assert_eq!(keys(&gap), vec![3, 5]);
        // Without a limit: every item, no next.
        let whole = page(all, None, None, |i| *i, "seq").unwrap();
        assert_eq!((whole.items.len(), whole.next), (5, None));
    }

    #[test]
    fn a_bad_limit_or_cursor_is_a_400() {
        for (limit, after) in [
            (Some(0), None),
            (Some(MAX_LIMIT + 1), None),
            (None, Some("x")),
        ] {
            let e = page(vec![1i64], limit, after, |i| *i, "scan seq")
                .err()
                .expect("refused");
            assert_eq!(
                e.status,
                axum::http::StatusCode::BAD_REQUEST,
                "{}",
                e.message
            );
        }
    }

    #[test]
    fn the_next_link_keeps_the_arguments_and_replaces_after() {
        let uri = OriginalUri(
            "/api/v1/changes?since=2026-01-01T00:00:00Z&limit=2&after=1"
                .parse()
                .unwrap(),
        );
        let p = Page {
            items: vec![1],
            next: Some("F 1".to_string()),
        };
        let h = link(&uri, &p);
        assert_eq!(
            h[header::LINK],
            "</api/v1/changes?since=2026-01-01T00:00:00Z&limit=2&after=F%201>; rel=\"next\""
        );
    }
}
