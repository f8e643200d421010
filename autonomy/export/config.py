"""Settings of the exports: CoT for TAK, EarthRanger observations."""

from __future__ import annotations

import urllib.parse

from pydantic import Field, field_validator

from perception.configuration import StrictModel


class CotConfig(StrictModel):
    type: str = Field(
        "a-u-G",
        pattern=r"^[a-z](-[A-Za-z0-9]+)*$",
        min_length=1,
        max_length=64,
        description="CoT event type of an animal (a-u-G: unknown ground track)",
    )
    stale_s: float = Field(
        60.0, gt=0.0, le=86_400.0, description="a CoT event goes stale this long after it was generated"
    )
    le_m: float = Field(
        9_999_999.0,
        gt=0.0,
        le=9_999_999.0,
        description="CoT vertical error (le); 9999999 is CoT's 'unknown', the ground altitude has no error estimate",
    )
    uid_prefix: str = Field(
        "wildlive", pattern=r"^[A-Za-z0-9_.-]+$", max_length=64, description="prefix of the stable per-animal CoT uid"
    )
    udp_host: str = Field(
        "127.0.0.1", min_length=1, max_length=253, description="live CoT is sent to this UDP host (loopback by default)"
    )
    udp_port: int = Field(6969, ge=1, le=65_535, description="live CoT UDP port")
    live: bool = Field(False, description="publish CoT over UDP during a mission")
    live_interval_s: float = Field(
        1.0, ge=0.1, le=3_600.0, description="seconds between live CoT updates of one animal"
    )


def check_site_url(url: str) -> str:
    """``url`` if it can be the base of the EarthRanger API: http(s), a host, nothing after the path.

    The token is sent to this URL, so it must say exactly where: no
    credentials (they would be printed with every error), no query or fragment
    (the API path is appended to it), no spaces or control characters.
    """
    if any(c.isspace() or not c.isprintable() for c in url):
        raise ValueError("the EarthRanger URL must not contain spaces or control characters")
    try:
        parts = urllib.parse.urlsplit(url)
        port = parts.port
    except ValueError:  # a malformed [IPv6] host, or a port that is not a number in 0..65535
        raise ValueError("the EarthRanger URL must be http(s)://HOST[:PORT][/PATH] with a port in 1..65535") from None
    if parts.scheme.lower() not in ("http", "https"):
        raise ValueError("the EarthRanger URL must start with http:// or https://")
    if not parts.hostname:
        raise ValueError("the EarthRanger URL must name a host")
    if port == 0:
        raise ValueError("the EarthRanger URL port must be in 1..65535")
    if parts.username is not None or parts.password is not None:
        raise ValueError("the EarthRanger URL must not hold credentials; put the token in token_file")
    if parts.query or parts.fragment:
        raise ValueError("the EarthRanger URL must not have a query or fragment")
    return url


class EarthRangerConfig(StrictModel):
    url: str = Field(
        "",
        max_length=2_048,
        description="EarthRanger site (http or https, no query), e.g. https://yoursite.pamdas.org; empty means none configured",
    )
    provider_key: str = Field(
        "wildlive",
        pattern=r"^[A-Za-z0-9][A-Za-z0-9_.-]*$",
        min_length=1,
        max_length=128,
        description=(
            "generic sensor provider key of the /sensors/generic/{provider_key}/status endpoint (letters, digits, _.-)"
        ),
    )
    token_file: str = Field(
        "",
        max_length=4_096,
        description="owner-only (chmod 600) file holding the EarthRanger bearer token; empty sends no Authorization header",
    )
    batch_size: int = Field(
        100, ge=1, le=100, description="observations per POST request (EarthRanger takes at most 100)"
    )
    queue_dir: str = Field(
        "runs/earthranger-queue",
        min_length=1,
        max_length=4_096,
        description="durable upload queue; observations wait here until the server acknowledges them",
    )
    timeout_s: float = Field(10.0, gt=0.0, le=300.0, description="HTTP request timeout")
    retry_initial_s: float = Field(
        1.0, gt=0.0, le=600.0, description="first retry delay after a failed upload; doubles per failure"
    )
    retry_max_s: float = Field(60.0, gt=0.0, le=3_600.0, description="longest delay between upload retries")
    live: bool = Field(False, description="queue observations during a mission and upload when a link is available")
    live_interval_s: float = Field(
        10.0, ge=1.0, le=3_600.0, description="seconds between live observations of one animal"
    )

    @field_validator("url")
    @classmethod
    def _site_url(cls, url: str) -> str:
        return check_site_url(url) if url else url


class ExportConfig(StrictModel):
    cot: CotConfig = Field(default_factory=CotConfig, description="Cursor on Target for TAK")
    earthranger: EarthRangerConfig = Field(
        default_factory=EarthRangerConfig, description="EarthRanger generic sensor uploads"
    )
