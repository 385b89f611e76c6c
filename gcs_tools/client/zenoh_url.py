"""The address of a vehicle reached by MAVLink over Zenoh: ``zenoh:ENDPOINT[?prefix=NAMESPACE]``, parsed.

A module of its own, apart from the connection (gcs_tools.client.zenoh_link, a pymavlink mavfile), so the SITL
names its own address without loading pymavlink's mavutil.
"""

from __future__ import annotations

from dataclasses import dataclass

import zenoh

from gcs_tools.client.zenoh_keys import check_endpoint, zenoh_message
from gcs_tools.errors import GcsError

SCHEME = "zenoh:"


class ZenohLinkError(GcsError, ValueError):
    """A zenoh: URL that does not parse, or a session Zenoh cannot open."""


@dataclass(frozen=True)
class ZenohTarget:
    """Where a zenoh: URL points: the endpoint to connect to and the MAVLink namespace under it."""

    endpoint: str
    namespace: str = ""

    @property
    def url(self) -> str:
        return SCHEME + self.endpoint + (f"?prefix={self.namespace}" if self.namespace else "")


def parse_url(url: str) -> ZenohTarget:
    """The target of ``zenoh:ENDPOINT[?prefix=NAMESPACE]``; ZenohLinkError if malformed."""
    if not url.startswith(SCHEME):
        raise ZenohLinkError(f"{url!r}: expected zenoh:ENDPOINT[?prefix=NAMESPACE]")
    endpoint, _, query = url[len(SCHEME):].partition("?")
    options = dict(part.partition("=")[::2] for part in query.split("&") if part)
    unknown = set(options) - {"prefix"}
    if unknown:
        raise ZenohLinkError(f"{url!r}: unknown option {sorted(unknown)[0]!r} (only prefix=NAMESPACE)")
    try:
        check_endpoint(endpoint)
    except GcsError as exc:
        raise ZenohLinkError(f"{url!r}: {exc}") from None
    namespace = options.get("prefix", "")
    if any(c in namespace for c in "*$?#"):
        raise ZenohLinkError(f"{url!r}: prefix {namespace!r}: wildcards (* $*) and ? # are not allowed")
    if namespace:
        try:
            zenoh.KeyExpr(namespace)
        except zenoh.ZError as exc:
            raise ZenohLinkError(f"{url!r}: prefix {namespace!r} is not a key expression "
                                 f"({zenoh_message(exc)})") from None
    return ZenohTarget(endpoint, namespace)
