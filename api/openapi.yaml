openapi: 3.0.3
info:
  title: floodsph job service
  version: "1"
  description: |
    Submit flood scenarios (SCENARIO.md), follow their runs, fetch their results.
    Errors are JSON: { "error": code, "message": text, "path": JSON path or null }.
    Results are complete only when the job's status is `succeeded`.
paths:
  /healthz:
    get:
      summary: Liveness and database check
      responses:
        "200": { description: OK, content: { application/json: { schema: { type: object, properties: { status: { type: string, enum: [ok] } } } } } }
        "500": { $ref: "#/components/responses/Error" }
  /metrics:
    get:
      summary: Prometheus text format (jobs by status, queue depth, particle-steps per second, request counts)
      responses:
        "200": { description: Metrics, content: { text/plain: { schema: { type: string } } } }
  /v1/jobs:
    post:
      summary: Submit a scenario
      requestBody:
        required: true
        description: A scenario document, version 1 (SCENARIO.md). `ascii_grid_file` is refused; send the grid's text. The body limit is 64 MiB by default.
        content: { application/json: { schema: { type: object } } }
      responses:
        "202":
          description: Queued
          headers: { Location: { schema: { type: string }, description: "/v1/jobs/{id}" } }
          content: { application/json: { schema: { $ref: "#/components/schemas/Job" } } }
        "400": { $ref: "#/components/responses/Error" }
        "413": { $ref: "#/components/responses/Error" }
        "422": { $ref: "#/components/responses/Error" }
    get:
      summary: List jobs, newest first
      parameters:
        - { name: status, in: query, schema: { $ref: "#/components/schemas/Status" } }
        - { name: limit, in: query, schema: { type: integer, minimum: 1, maximum: 1000, default: 50 } }
        - { name: cursor, in: query, description: "next_cursor of the previous page", schema: { type: string } }
      responses:
        "200":
          description: A page of jobs
          content:
            application/json:
              schema:
                type: object
                properties:
                  jobs: { type: array, items: { $ref: "#/components/schemas/Job" } }
                  next_cursor: { type: string, nullable: true }
        "400": { $ref: "#/components/responses/Error" }
  /v1/jobs/{id}:
    parameters: [ { $ref: "#/components/parameters/Id" } ]
    get:
      summary: A job (status, progress, attempts, error, summary)
      responses:
        "200": { description: The job, content: { application/json: { schema: { $ref: "#/components/schemas/Job" } } } }
        "404": { $ref: "#/components/responses/Error" }
  /v1/jobs/{id}/scenario:
    parameters: [ { $ref: "#/components/parameters/Id" } ]
    get:
      summary: The scenario as submitted
      responses:
        "200": { description: The document, content: { application/json: { schema: { type: object } } } }
        "404": { $ref: "#/components/responses/Error" }
  /v1/jobs/{id}/cancel:
    parameters: [ { $ref: "#/components/parameters/Id" } ]
    post:
      summary: Cancel a job (queued at once, running within a second)
      responses:
        "200": { description: "Was queued: now cancelled", content: { application/json: { schema: { $ref: "#/components/schemas/Job" } } } }
        "202": { description: "Is running: cancel requested", content: { application/json: { schema: { $ref: "#/components/schemas/Job" } } } }
        "404": { $ref: "#/components/responses/Error" }
        "409": { $ref: "#/components/responses/Error" }
  /v1/jobs/{id}/gauges:
    parameters: [ { $ref: "#/components/parameters/Id" } ]
    get:
      summary: Gauge time series (of the current attempt; complete when the job succeeded)
      parameters:
        - { name: since, in: query, description: only samples with t > since, schema: { type: number } }
        - { name: format, in: query, schema: { type: string, enum: [json, csv], default: json } }
      responses:
        "200":
          description: "JSON, or with format=csv exactly the CLI's gauges.csv. Header floodsph-results-complete: true|false."
          content:
            text/csv: { schema: { type: string } }
            application/json:
              schema:
                type: object
                properties:
                  status: { $ref: "#/components/schemas/Status" }
                  complete: { type: boolean }
                  gauges:
                    type: array
                    items:
                      type: object
                      properties:
                        name: { type: string }
                        kind: { type: string, enum: [point, line] }
                        samples:
                          type: array
                          items:
                            type: object
                            properties:
                              t: { type: number }
                              depth: { type: number, nullable: true }
                              level: { type: number, nullable: true }
                              vx: { type: number, nullable: true }
                              vy: { type: number, nullable: true }
                              discharge: { type: number, nullable: true }
        "400": { $ref: "#/components/responses/Error" }
        "404": { $ref: "#/components/responses/Error" }
  /v1/jobs/{id}/extent:
    parameters: [ { $ref: "#/components/parameters/Id" } ]
    get:
      summary: Maximum inundation extent (the CLI's extent.geojson)
      responses:
        "200": { description: GeoJSON FeatureCollection, content: { application/geo+json: { schema: { type: object } } } }
        "404": { $ref: "#/components/responses/Error" }
        "409": { $ref: "#/components/responses/Error" }
  /v1/jobs/{id}/max-depth:
    parameters: [ { $ref: "#/components/parameters/Id" } ]
    get:
      summary: Maximum depth grid (the CLI's max_depth.asc, ESRI ASCII)
      responses:
        "200": { description: ESRI ASCII grid, content: { text/plain: { schema: { type: string } } } }
        "404": { $ref: "#/components/responses/Error" }
        "409": { $ref: "#/components/responses/Error" }
  /v1/jobs/{id}/arrival-time:
    parameters: [ { $ref: "#/components/parameters/Id" } ]
    get:
      summary: Arrival-time grid (the CLI's arrival_time.asc, ESRI ASCII)
      description: |
        Per extent cell, the simulated time (s) at which the depth first exceeded
        `output.wet_depth_m`; NODATA where it never did and outside the domain. 404 with
        `not_stored` for results stored before this grid existed.
      responses:
        "200": { description: ESRI ASCII grid, content: { text/plain: { schema: { type: string } } } }
        "404": { $ref: "#/components/responses/Error" }
        "409": { $ref: "#/components/responses/Error" }
  /v1/jobs/{id}/max-velocity:
    parameters: [ { $ref: "#/components/parameters/Id" } ]
    get:
      summary: Maximum-velocity grid (the CLI's max_velocity.asc, ESRI ASCII)
      description: |
        Per extent cell, the maximum speed |v| (m/s) reached while the depth exceeded
        `output.wet_depth_m`; NODATA where it never did and outside the domain. 404 with
        `not_stored` for results stored before this grid existed.
      responses:
        "200": { description: ESRI ASCII grid, content: { text/plain: { schema: { type: string } } } }
        "404": { $ref: "#/components/responses/Error" }
        "409": { $ref: "#/components/responses/Error" }
  /v1/jobs/{id}/events:
    parameters: [ { $ref: "#/components/parameters/Id" } ]
    get:
      summary: Server-Sent Events of the job
      description: |
        Events `status`, `progress`, `gauge` (a batch of new samples, per gauge, with the attempt
        number: a new attempt's first `status` event means the series restarts), `done` (status,
        summary, error). Every event has an id; a `Last-Event-ID` header resumes exactly after it.
        The stream ends after `done`. Idle streams get keep-alive comments.
      parameters:
        - { name: Last-Event-ID, in: header, schema: { type: integer, minimum: 0 } }
      responses:
        "200": { description: An event stream, content: { text/event-stream: { schema: { type: string } } } }
        "400": { $ref: "#/components/responses/Error" }
        "404": { $ref: "#/components/responses/Error" }
components:
  parameters:
    Id: { name: id, in: path, required: true, schema: { type: string, format: uuid } }
  responses:
    Error:
      description: An error
      content:
        application/json:
          schema:
            type: object
            required: [error, message]
            properties:
              error: { type: string, description: "machine-readable code: malformed_json, invalid_scenario, body_too_large, not_found, job_finished, not_ready, bad_request, internal" }
              message: { type: string }
              path: { type: string, nullable: true, description: JSON path of the offending field }
  schemas:
    Status: { type: string, enum: [queued, running, succeeded, failed, cancelled] }
    Job:
      type: object
      properties:
        id: { type: string, format: uuid }
        name: { type: string, nullable: true }
        status: { $ref: "#/components/schemas/Status" }
        attempts: { type: integer }
        max_attempts: { type: integer }
        cancel_requested: { type: boolean }
        duration_s: { type: number }
        progress:
          type: object
          nullable: true
          properties:
            simulated_s: { type: number }
            duration_s: { type: number }
            fraction: { type: number }
            steps: { type: integer }
            particles: { type: integer }
            wall_s: { type: number }
            eta_s: { type: number, nullable: true }
        error: { type: string, nullable: true }
        summary: { type: object, nullable: true, description: "summary.json of the run" }
        results_complete: { type: boolean }
        created_at: { type: string, format: date-time }
        started_at: { type: string, format: date-time, nullable: true }
        finished_at: { type: string, format: date-time, nullable: true }
        links: { type: object, additionalProperties: { type: string } }
